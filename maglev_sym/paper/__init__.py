"""The paper as printed, under its own names: the printed equations transcribed as printed
(:mod:`.printed`), the beam balance and its two controllers under the paper's names
(:mod:`.names`), and the check of every printed equation against the derivation
(:mod:`.check`: the checks, run by :mod:`.checker`, reported by :mod:`.check_report`)."""
