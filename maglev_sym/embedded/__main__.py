"""``python -m maglev_sym.embedded CHECK``: the same as ``maglev-sym embedded CHECK``.

An entry point only (nothing imports it), so it may use the command line of the layer above.
"""

import sys

from ..cli import main

if __name__ == "__main__":
    sys.exit(main(["embedded", *sys.argv[1:]]))
