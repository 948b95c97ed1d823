"""Pinned static-analysis counts of the later additions to the generated API (data of
:mod:`.static_pins`, which merges them into ``PINNED``): the tick-count entry points,
the nested_integral and super_twisting controllers' functions and the bit-pattern test
of all_finite."""

from __future__ import annotations

__all__ = ["TICKS", "NESTED_INTEGRAL", "SUPER_TWISTING", "ALL_FINITE"]

# ---- issue 15 item 4 (branch capi): the tick-count time entry points ref_<name>_ticks
# and their static helpers (two_sum, two_prod, dd_add, tick_time, reduce_period,
# valid_tick), both precisions; merged into PINNED below. Removed with them: the four
# misra-c2012-8.7 pins of maglev[f]_ref_bezier / maglev[f]_ref_sine (now also called by
# the *_ticks functions of their own file, so 8.7 no longer applies) ----
TICKS: dict[tuple[str, str], dict[str, int]] = {
    ('clang-tidy', 'bugprone-easily-swappable-parameters'): {
        'maglev.c:maglev_two_prod': 1,
        'maglev.c:maglev_two_sum': 1,
        'maglev_f32.c:maglevf_two_prod': 1,
        'maglev_f32.c:maglevf_two_sum': 1,
    },
    ('clang-tidy', 'readability-identifier-length'): {
        'maglev.c:maglev_dd_add': 6,
        'maglev.c:maglev_reduce_period': 9,
        'maglev.c:maglev_ref_bezier_ticks': 6,
        'maglev.c:maglev_ref_sine_ticks': 10,
        'maglev.c:maglev_tick_time': 5,
        'maglev.c:maglev_two_prod': 12,
        'maglev.c:maglev_two_sum': 6,
        'maglev.c:maglev_valid_tick': 1,
        'maglev_f32.c:maglevf_dd_add': 6,
        'maglev_f32.c:maglevf_reduce_period': 9,
        'maglev_f32.c:maglevf_ref_bezier_ticks': 6,
        'maglev_f32.c:maglevf_ref_sine_ticks': 10,
        'maglev_f32.c:maglevf_tick_time': 5,
        'maglev_f32.c:maglevf_two_prod': 12,
        'maglev_f32.c:maglevf_two_sum': 6,
        'maglev_f32.c:maglevf_valid_tick': 1,
    },
    ('clang-tidy', 'readability-magic-numbers'): {
        'maglev.c:maglev_reduce_period': 2,
        'maglev.c:maglev_ref_sine_ticks': 3,
        'maglev.c:maglev_two_prod': 1,
        'maglev_f32.c:maglevf_reduce_period': 2,
        'maglev_f32.c:maglevf_ref_sine_ticks': 3,
        'maglev_f32.c:maglevf_two_prod': 1,
    },
    ('clang-tidy', 'readability-uppercase-literal-suffix'): {
        'maglev_f32.c:maglevf_reduce_period': 3,
        'maglev_f32.c:maglevf_ref_bezier_ticks': 2,
        'maglev_f32.c:maglevf_ref_sine_ticks': 3,
        'maglev_f32.c:maglevf_two_prod': 5,
    },
    ('cppcheck', 'misra-c2012-2.5'): {
        'maglev.h:#define MAGLEV_DEFAULT_tick': 1,
        'maglev.h:#define MAGLEV_LEN_tick': 1,
        'maglev.h:#define MAGLEV_NTICK_FUNCTIONS': 1,
        'maglev_f32.h:#define MAGLEVF_DEFAULT_tick': 1,
    },
    ('cppcheck', 'misra-c2012-20.7'): {
        'maglev.h:#define MAGLEV_FOR_EACH_TICK_FUNCTION': 1,
        'maglev_f32.h:#define MAGLEV_FOR_EACH_TICK_FUNCTION': 1,
    },
    ('cppcheck', 'unusedFunction'): {
        'maglev.c:maglev_ref_bezier_ticks': 1,
        'maglev.c:maglev_ref_sine_ticks': 1,
        'maglev_f32.c:maglevf_ref_bezier_ticks': 1,
        'maglev_f32.c:maglevf_ref_sine_ticks': 1,
    },
}


#: the nested_integral controller's functions (a controller with an internal state:
#: the same kinds of findings as the other controllers' functions, plus the cognitive
#: complexity of its kernels, allowed in static_analysis.ALLOWED with its reason)
NESTED_INTEGRAL: dict[tuple[str, str], dict[str, int]] = {
    ('clang-tidy', 'bugprone-easily-swappable-parameters'): {
        'maglev.c:maglev_k_nested_integral': 1,
        'maglev.c:maglev_k_nested_integral_lyapunov': 1,
        'maglev.c:maglev_k_stage_nested_integral': 1,
        'maglev_f32.c:maglevf_k_nested_integral': 1,
        'maglev_f32.c:maglevf_k_nested_integral_lyapunov': 1,
        'maglev_f32.c:maglevf_k_stage_nested_integral': 1,
    },
    ('clang-tidy', 'readability-function-cognitive-complexity'): {
        'maglev.c:maglev_k_nested_integral': 1,
        'maglev.c:maglev_k_stage_nested_integral': 1,
        'maglev_f32.c:maglevf_k_nested_integral': 1,
        'maglev_f32.c:maglevf_k_stage_nested_integral': 1,
    },
    ('clang-tidy', 'readability-identifier-length'): {
        'maglev.c:maglev_k_nested_integral': 11,
        'maglev.c:maglev_k_nested_integral_lyapunov': 11,
        'maglev.c:maglev_k_stage_nested_integral': 11,
        'maglev.c:maglev_nested_integral': 2,
        'maglev.c:maglev_nested_integral_batch': 3,
        'maglev.c:maglev_nested_integral_lyapunov': 2,
        'maglev.c:maglev_nested_integral_lyapunov_batch': 3,
        'maglev.c:maglev_stage_nested_integral': 2,
        'maglev.c:maglev_stage_nested_integral_batch': 3,
        'maglev.c:maglev_valid_nested_integral': 1,
        'maglev_f32.c:maglevf_k_nested_integral': 11,
        'maglev_f32.c:maglevf_k_nested_integral_lyapunov': 11,
        'maglev_f32.c:maglevf_k_stage_nested_integral': 11,
        'maglev_f32.c:maglevf_nested_integral': 2,
        'maglev_f32.c:maglevf_nested_integral_batch': 3,
        'maglev_f32.c:maglevf_nested_integral_lyapunov': 2,
        'maglev_f32.c:maglevf_nested_integral_lyapunov_batch': 3,
        'maglev_f32.c:maglevf_stage_nested_integral': 2,
        'maglev_f32.c:maglevf_stage_nested_integral_batch': 3,
        'maglev_f32.c:maglevf_valid_nested_integral': 1,
    },
    ('clang-tidy', 'readability-magic-numbers'): {
        'maglev.c:maglev_k_nested_integral': 8,
        'maglev.c:maglev_k_nested_integral_lyapunov': 18,
        'maglev.c:maglev_k_stage_nested_integral': 13,
        'maglev.c:maglev_nested_integral_lyapunov': 3,
        'maglev.c:maglev_stage_nested_integral': 3,
        'maglev.c:maglev_valid_nested_integral': 2,
        'maglev_f32.c:maglevf_k_nested_integral': 8,
        'maglev_f32.c:maglevf_k_nested_integral_lyapunov': 18,
        'maglev_f32.c:maglevf_k_stage_nested_integral': 13,
        'maglev_f32.c:maglevf_nested_integral_lyapunov': 3,
        'maglev_f32.c:maglevf_stage_nested_integral': 3,
        'maglev_f32.c:maglevf_valid_nested_integral': 2,
    },
    ('clang-tidy', 'readability-uppercase-literal-suffix'): {
        'maglev_f32.c:maglevf_k_nested_integral': 6,
        'maglev_f32.c:maglevf_k_nested_integral_lyapunov': 4,
        'maglev_f32.c:maglevf_k_stage_nested_integral': 6,
        'maglev_f32.c:maglevf_valid_nested_integral': 2,
    },
    ('cppcheck', 'misra-c2012-2.5'): {
        'maglev.h:#define MAGLEV_DEFAULT_nested_integral': 1,
        'maglev.h:#define MAGLEV_DEFAULT_xa_nested_integral': 1,
        'maglev.h:#define MAGLEV_LEN_nested_integral': 1,
        'maglev.h:#define MAGLEV_LEN_xa_nested_integral': 1,
        'maglev_f32.h:#define MAGLEVF_DEFAULT_nested_integral': 1,
        'maglev_f32.h:#define MAGLEVF_DEFAULT_xa_nested_integral': 1,
    },
    ('cppcheck', 'misra-c2012-8.7'): {
        'maglev.c:maglev_nested_integral': 1,
        'maglev.c:maglev_nested_integral_lyapunov': 1,
        'maglev.c:maglev_stage_nested_integral': 1,
        'maglev_f32.c:maglevf_nested_integral': 1,
        'maglev_f32.c:maglevf_nested_integral_lyapunov': 1,
        'maglev_f32.c:maglevf_stage_nested_integral': 1,
    },
    ('cppcheck', 'unusedFunction'): {
        'maglev.c:maglev_nested_integral_batch': 1,
        'maglev.c:maglev_nested_integral_lyapunov_batch': 1,
        'maglev.c:maglev_stage_nested_integral_batch': 1,
        'maglev_f32.c:maglevf_nested_integral_batch': 1,
        'maglev_f32.c:maglevf_nested_integral_lyapunov_batch': 1,
        'maglev_f32.c:maglevf_stage_nested_integral_batch': 1,
    },
}


#: the super_twisting controller's functions (issue 13 item 3: a second controller with an
#: internal state, the integral z of the super-twisting term): the same kinds and sites as
#: nested_integral's, each covered by the same allowance of static_analysis.ALLOWED -- the
#: kernels' CasADi work-vector names and derived coefficients (the 1/2 of 1/p, the -2 of h,
#: the +-1 of sign(sigma), CasADi's 0.5 threshold of its boolean selects), the wrappers'
#: argument names and buffer lengths,
#: the unused-in-one-file batch forms and the exported default/length macros; no cognitive
#: complexity finding (a single sign switch and the anti-windup test)
SUPER_TWISTING: dict[tuple[str, str], dict[str, int]] = {
    ('clang-tidy', 'bugprone-easily-swappable-parameters'): {
        'maglev.c:maglev_k_stage_super_twisting': 1,
        'maglev.c:maglev_k_super_twisting': 1,
        'maglev.c:maglev_k_super_twisting_surface': 1,
        'maglev_f32.c:maglevf_k_stage_super_twisting': 1,
        'maglev_f32.c:maglevf_k_super_twisting': 1,
        'maglev_f32.c:maglevf_k_super_twisting_surface': 1,
    },
    ('clang-tidy', 'readability-identifier-length'): {
        'maglev.c:maglev_k_stage_super_twisting': 11,
        'maglev.c:maglev_k_super_twisting': 11,
        'maglev.c:maglev_k_super_twisting_surface': 11,
        'maglev.c:maglev_stage_super_twisting': 2,
        'maglev.c:maglev_stage_super_twisting_batch': 3,
        'maglev.c:maglev_super_twisting': 2,
        'maglev.c:maglev_super_twisting_batch': 3,
        'maglev.c:maglev_super_twisting_surface': 2,
        'maglev.c:maglev_super_twisting_surface_batch': 3,
        'maglev.c:maglev_valid_super_twisting': 1,
        'maglev_f32.c:maglevf_k_stage_super_twisting': 11,
        'maglev_f32.c:maglevf_k_super_twisting': 11,
        'maglev_f32.c:maglevf_k_super_twisting_surface': 11,
        'maglev_f32.c:maglevf_stage_super_twisting': 2,
        'maglev_f32.c:maglevf_stage_super_twisting_batch': 3,
        'maglev_f32.c:maglevf_super_twisting': 2,
        'maglev_f32.c:maglevf_super_twisting_batch': 3,
        'maglev_f32.c:maglevf_super_twisting_surface': 2,
        'maglev_f32.c:maglevf_super_twisting_surface_batch': 3,
        'maglev_f32.c:maglevf_valid_super_twisting': 1,
    },
    ('clang-tidy', 'readability-magic-numbers'): {
        'maglev.c:maglev_k_stage_super_twisting': 11,
        'maglev.c:maglev_k_super_twisting': 6,
        'maglev.c:maglev_k_super_twisting_surface': 6,
        'maglev.c:maglev_stage_super_twisting': 3,
        'maglev.c:maglev_super_twisting_surface': 2,
        'maglev_f32.c:maglevf_k_stage_super_twisting': 11,
        'maglev_f32.c:maglevf_k_super_twisting': 6,
        'maglev_f32.c:maglevf_k_super_twisting_surface': 6,
        'maglev_f32.c:maglevf_stage_super_twisting': 3,
        'maglev_f32.c:maglevf_super_twisting_surface': 2,
    },
    ('clang-tidy', 'readability-uppercase-literal-suffix'): {
        'maglev_f32.c:maglevf_k_stage_super_twisting': 5,
        'maglev_f32.c:maglevf_k_super_twisting': 5,
        'maglev_f32.c:maglevf_k_super_twisting_surface': 4,
    },
    ('cppcheck', 'misra-c2012-2.5'): {
        'maglev.h:#define MAGLEV_DEFAULT_super_twisting': 1,
        'maglev.h:#define MAGLEV_DEFAULT_xa_super_twisting': 1,
        'maglev.h:#define MAGLEV_LEN_super_twisting': 1,
        'maglev.h:#define MAGLEV_LEN_xa_super_twisting': 1,
        'maglev_f32.h:#define MAGLEVF_DEFAULT_super_twisting': 1,
        'maglev_f32.h:#define MAGLEVF_DEFAULT_xa_super_twisting': 1,
    },
    ('cppcheck', 'misra-c2012-8.7'): {
        'maglev.c:maglev_stage_super_twisting': 1,
        'maglev.c:maglev_super_twisting': 1,
        'maglev.c:maglev_super_twisting_surface': 1,
        'maglev_f32.c:maglevf_stage_super_twisting': 1,
        'maglev_f32.c:maglevf_super_twisting': 1,
        'maglev_f32.c:maglevf_super_twisting_surface': 1,
    },
    ('cppcheck', 'unusedFunction'): {
        'maglev.c:maglev_stage_super_twisting_batch': 1,
        'maglev.c:maglev_super_twisting_batch': 1,
        'maglev.c:maglev_super_twisting_surface_batch': 1,
        'maglev_f32.c:maglevf_stage_super_twisting_batch': 1,
        'maglev_f32.c:maglevf_super_twisting_batch': 1,
        'maglev_f32.c:maglevf_super_twisting_surface_batch': 1,
    },
}

# ---- branch simc: all_finite tests the bit pattern (memcpy of the double / float into a
# uint64_t / uint32_t; isfinite() was vectorised by GCC into signalling compares): one
# misra-c2012-21.15 per precision, explained in static_analysis.ALLOWED ----
ALL_FINITE: dict[tuple[str, str], dict[str, int]] = {
    ('cppcheck', 'misra-c2012-21.15'): {
        'maglev.c:maglev_all_finite': 1,
        'maglev_f32.c:maglevf_all_finite': 1,
    },
}
