"""The controller models of the model-error tests, declared once: every parameter of the
paper's plant off by 5 % (the general kernel), and the same with the plant's inductance
(the exact_l kernel)."""

from __future__ import annotations

from maglev_sym.runtime.parameters import PAPER_PLANT as P

MODEL_ALL = P.replace(Ce=1.05 * P.Ce, J=P.J / 1.05, R=1.05 * P.R, L=P.L / 1.05, m=1.05 * P.m)
MODEL_ALL_EXACT_L = MODEL_ALL.replace(L=P.L)
