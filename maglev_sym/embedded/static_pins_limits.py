"""Pinned static-analysis counts of the runtime-limit entry points ``<ctrl>_limited``
(data of :mod:`.static_pins`, merged into ``PINNED``).

The same kinds of findings, under the same allowances (:data:`.static_analysis.ALLOWED`,
whose reasons apply unchanged), as the plain controller functions they extend: the
kernels' single-letter CasADi work variables and literal coefficients, the public
functions' external linkage (8.7, unusedFunction: called by the application), the
header's interface macros LEN_limits / DEFAULT_limits (2.5), and the validator
``valid_limits`` (its one-letter argument ``v``, as every validator; in float the
lowercase suffix of the i_min rule's ``0.0f``), the wrappers' kernel buffer length 5 of the
two stateful controllers (z', u and the aux values gap, current, p since i_min), and the
cognitive complexity of ``k_nested_integral_limited`` (the nested_integral law's
allowance, whose site pattern now names it). Measured with
``python -m maglev_sym embedded static-analysis`` on the generated files of this change.
"""

from __future__ import annotations

__all__ = ["LIMITED"]

LIMITED: dict[tuple[str, str], dict[str, int]] = {
    ('clang-tidy', 'bugprone-easily-swappable-parameters'): {
        'maglev.c:maglev_k_linearizing_limited': 1,
        'maglev.c:maglev_k_lqr_limited': 1,
        'maglev.c:maglev_k_nested_integral_limited': 1,
        'maglev.c:maglev_k_nested_limited': 1,
        'maglev.c:maglev_k_sliding_bl_limited': 1,
        'maglev.c:maglev_k_sliding_limited': 1,
        'maglev.c:maglev_k_super_twisting_limited': 1,
        'maglev_f32.c:maglevf_k_linearizing_limited': 1,
        'maglev_f32.c:maglevf_k_lqr_limited': 1,
        'maglev_f32.c:maglevf_k_nested_integral_limited': 1,
        'maglev_f32.c:maglevf_k_nested_limited': 1,
        'maglev_f32.c:maglevf_k_sliding_bl_limited': 1,
        'maglev_f32.c:maglevf_k_sliding_limited': 1,
        'maglev_f32.c:maglevf_k_super_twisting_limited': 1,
    },
    ('clang-tidy', 'readability-function-cognitive-complexity'): {
        'maglev.c:maglev_k_nested_integral_limited': 1,
        'maglev_f32.c:maglevf_k_nested_integral_limited': 1,
    },
    ('clang-tidy', 'readability-identifier-length'): {
        'maglev.c:maglev_k_linearizing_limited': 11,
        'maglev.c:maglev_k_lqr_limited': 11,
        'maglev.c:maglev_k_nested_integral_limited': 11,
        'maglev.c:maglev_k_nested_limited': 11,
        'maglev.c:maglev_k_sliding_bl_limited': 11,
        'maglev.c:maglev_k_sliding_limited': 11,
        'maglev.c:maglev_k_super_twisting_limited': 11,
        'maglev.c:maglev_linearizing_limited': 2,
        'maglev.c:maglev_linearizing_limited_batch': 3,
        'maglev.c:maglev_lqr_limited': 2,
        'maglev.c:maglev_lqr_limited_batch': 3,
        'maglev.c:maglev_nested_integral_limited': 2,
        'maglev.c:maglev_nested_integral_limited_batch': 3,
        'maglev.c:maglev_nested_limited': 2,
        'maglev.c:maglev_nested_limited_batch': 3,
        'maglev.c:maglev_sliding_bl_limited': 2,
        'maglev.c:maglev_sliding_bl_limited_batch': 3,
        'maglev.c:maglev_sliding_limited': 2,
        'maglev.c:maglev_sliding_limited_batch': 3,
        'maglev.c:maglev_super_twisting_limited': 2,
        'maglev.c:maglev_super_twisting_limited_batch': 3,
        'maglev.c:maglev_valid_limits': 1,
        'maglev_f32.c:maglevf_k_linearizing_limited': 11,
        'maglev_f32.c:maglevf_k_lqr_limited': 11,
        'maglev_f32.c:maglevf_k_nested_integral_limited': 11,
        'maglev_f32.c:maglevf_k_nested_limited': 11,
        'maglev_f32.c:maglevf_k_sliding_bl_limited': 11,
        'maglev_f32.c:maglevf_k_sliding_limited': 11,
        'maglev_f32.c:maglevf_k_super_twisting_limited': 11,
        'maglev_f32.c:maglevf_linearizing_limited': 2,
        'maglev_f32.c:maglevf_linearizing_limited_batch': 3,
        'maglev_f32.c:maglevf_lqr_limited': 2,
        'maglev_f32.c:maglevf_lqr_limited_batch': 3,
        'maglev_f32.c:maglevf_nested_integral_limited': 2,
        'maglev_f32.c:maglevf_nested_integral_limited_batch': 3,
        'maglev_f32.c:maglevf_nested_limited': 2,
        'maglev_f32.c:maglevf_nested_limited_batch': 3,
        'maglev_f32.c:maglevf_sliding_bl_limited': 2,
        'maglev_f32.c:maglevf_sliding_bl_limited_batch': 3,
        'maglev_f32.c:maglevf_sliding_limited': 2,
        'maglev_f32.c:maglevf_sliding_limited_batch': 3,
        'maglev_f32.c:maglevf_super_twisting_limited': 2,
        'maglev_f32.c:maglevf_super_twisting_limited_batch': 3,
        'maglev_f32.c:maglevf_valid_limits': 1,
    },
    ('clang-tidy', 'readability-magic-numbers'): {
        'maglev.c:maglev_k_linearizing_limited': 5,
        'maglev.c:maglev_k_lqr_limited': 5,
        'maglev.c:maglev_k_nested_integral_limited': 8,
        'maglev.c:maglev_k_nested_limited': 5,
        'maglev.c:maglev_k_sliding_bl_limited': 5,
        'maglev.c:maglev_k_sliding_limited': 5,
        'maglev.c:maglev_k_super_twisting_limited': 6,
        'maglev_f32.c:maglevf_k_linearizing_limited': 5,
        'maglev_f32.c:maglevf_k_lqr_limited': 5,
        'maglev_f32.c:maglevf_k_nested_integral_limited': 8,
        'maglev_f32.c:maglevf_k_nested_limited': 5,
        'maglev_f32.c:maglevf_k_sliding_bl_limited': 5,
        'maglev_f32.c:maglevf_k_sliding_limited': 5,
        'maglev_f32.c:maglevf_k_super_twisting_limited': 6,
        # the wrappers' kernel buffer of 5 (z', u, and the aux gap, current, p since
        # i_min): buf[5] and all_finite(buf, 5), the existing wrappers' allowance
        'maglev.c:maglev_nested_integral_limited': 2,
        'maglev.c:maglev_super_twisting_limited': 2,
        'maglev_f32.c:maglevf_nested_integral_limited': 2,
        'maglev_f32.c:maglevf_super_twisting_limited': 2,
    },
    ('clang-tidy', 'readability-uppercase-literal-suffix'): {
        'maglev_f32.c:maglevf_k_linearizing_limited': 2,
        'maglev_f32.c:maglevf_k_lqr_limited': 2,
        'maglev_f32.c:maglevf_k_nested_integral_limited': 6,
        'maglev_f32.c:maglevf_k_nested_limited': 2,
        'maglev_f32.c:maglevf_k_sliding_bl_limited': 4,
        'maglev_f32.c:maglevf_k_sliding_limited': 3,
        'maglev_f32.c:maglevf_k_super_twisting_limited': 5,
        # the float validator's 0.0f of the i_min rule (0 or a positive normal number)
        'maglev_f32.c:maglevf_valid_limits': 1,
    },
    ('cppcheck', 'misra-c2012-2.5'): {
        'maglev.h:#define MAGLEV_DEFAULT_limits': 1,
        'maglev.h:#define MAGLEV_LEN_limits': 1,
        'maglev_f32.h:#define MAGLEVF_DEFAULT_limits': 1,
    },
    ('cppcheck', 'misra-c2012-8.7'): {
        'maglev.c:maglev_linearizing_limited': 1,
        'maglev.c:maglev_lqr_limited': 1,
        'maglev.c:maglev_nested_integral_limited': 1,
        'maglev.c:maglev_nested_limited': 1,
        'maglev.c:maglev_sliding_bl_limited': 1,
        'maglev.c:maglev_sliding_limited': 1,
        'maglev.c:maglev_super_twisting_limited': 1,
        'maglev_f32.c:maglevf_linearizing_limited': 1,
        'maglev_f32.c:maglevf_lqr_limited': 1,
        'maglev_f32.c:maglevf_nested_integral_limited': 1,
        'maglev_f32.c:maglevf_nested_limited': 1,
        'maglev_f32.c:maglevf_sliding_bl_limited': 1,
        'maglev_f32.c:maglevf_sliding_limited': 1,
        'maglev_f32.c:maglevf_super_twisting_limited': 1,
    },
    ('cppcheck', 'unusedFunction'): {
        'maglev.c:maglev_linearizing_limited_batch': 1,
        'maglev.c:maglev_lqr_limited_batch': 1,
        'maglev.c:maglev_nested_integral_limited_batch': 1,
        'maglev.c:maglev_nested_limited_batch': 1,
        'maglev.c:maglev_sliding_bl_limited_batch': 1,
        'maglev.c:maglev_sliding_limited_batch': 1,
        'maglev.c:maglev_super_twisting_limited_batch': 1,
        'maglev_f32.c:maglevf_linearizing_limited_batch': 1,
        'maglev_f32.c:maglevf_lqr_limited_batch': 1,
        'maglev_f32.c:maglevf_nested_integral_limited_batch': 1,
        'maglev_f32.c:maglevf_nested_limited_batch': 1,
        'maglev_f32.c:maglevf_sliding_bl_limited_batch': 1,
        'maglev_f32.c:maglevf_sliding_limited_batch': 1,
        'maglev_f32.c:maglevf_super_twisting_limited_batch': 1,
    },
}
