"""Records for :mod:`maglev_sym.analysis.identify`: a simulated rig (hidden parameters,
noise, 12-bit quantisation), the record's CSV, and the parameter and uncertainty sets
it writes (docs/IDENTIFY.md).

Simulated rig (:func:`rig_record`): the closed loop of ``simulate`` with the controller
``lqi`` on its nominal model (the plant runs the hidden parameters), the plant's sine
reference :data:`SPEED` times faster than its default (beam balance 0.4 +- 0.1 rad at
0.5 Hz, ball 6 +- 1 mm at 2 Hz), the controller held over 1 ms, RK4 at 0.25 ms, 10 s;
x1 and x3 logged every 1 ms, each with white Gaussian noise of one LSB and quantised by
a 12-bit ADC over [0, 2 max] of the clean signal (seeds 0-19: beam balance x1 over
[0, 1.00] rad, 0.24 mrad a step, x3 over [0, 18.7-19.3] A, 4.6 mA, its peak the first
step's current; ball x1 over [0, 14] mm, 3.4 um, x3 over [0, 1.9-2.1] A, 0.49 mA); u is
recorded exactly (the controller computed it; no voltage limit: the beam balance's first
step asks up to 217 V).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from ..files.atomic_io import atomic_write_text
from ..plants import Plant, get_plant
from ..references import REFERENCES
from ..runtime.parameters import plant_params_class
from ..runtime.simulation import simulate
from .identify import Identification, identify
from .identify_model import checked_fit, measured

__all__ = ["SPEED", "BITS", "hidden_params", "rig_record", "adc", "coverage", "columns", "read_record",
           "record_csv", "parameter_set", "uncertainty_set", "sweep_spec", "write_sets",
           "read_parameter_set"]

SPEED, BITS, SAMPLE, DT, SPREAD = 4.0, 12, 1e-3, 2.5e-4, 0.1
FORMAT = "maglev_sym parameter set"
UNCERTAINTY_FORMAT = "maglev_sym uncertainty set"


def hidden_params(plant: Plant, seed: int, spread: float = SPREAD, fit=None):
    """The declared parameters with each fitted one scaled by U(1 - spread, 1 + spread)."""
    rng = np.random.default_rng([seed, 27])
    rel = {n: float(rng.uniform(-spread, spread)) for n in checked_fit(plant, fit)}
    return plant_params_class(plant)().perturbed(**rel)


def adc(v: np.ndarray, lo: float, hi: float, bits: int = BITS) -> np.ndarray:
    """``v`` read by a ``bits``-bit ADC over [lo, hi] (mid-tread, clipped to the range)."""
    q = (hi - lo) / 2 ** bits
    return lo + q * np.clip(np.round((v - lo) / q), 0, 2 ** bits - 1)


def rig_record(plant: str | Plant | None, hidden, seed: int, t_final: float = 10.0,
               controller: str = "lqi"):
    """A simulated rig record (see the module docstring).

    Returns
    -------
    t, u : ndarray, shape (N,)
    y : ndarray, shape (N, 2)
        Noisy, quantised x1 and x3.
    ranges : list of (float, float)
        The ADC range of each channel.
    """
    plant = get_plant(plant)
    c, a, w = plant.default_reference(REFERENCES["sine"])
    ref = REFERENCES["sine"].dataclass(c, a, w * SPEED)
    nominal = plant_params_class(plant)()
    r = simulate(controller, "sine", t_final=t_final, dt=DT, params=hidden,
                 controller_params=nominal, sample_period=SAMPLE, plant=plant,
                 reference_params=ref)
    if not r.completed:
        raise ValueError(f"the simulated rig stopped: {r.status} at t = {r.t_stop:g} s")
    every = int(round(SAMPLE / DT))
    t, u, x = r.t[::every], r.u[::every], r.x[::every][:, list(measured(plant))]
    rng = np.random.default_rng([seed, 12])
    y, ranges = np.empty_like(x), []
    for j in range(x.shape[1]):
        hi = 2.0 * float(np.abs(x[:, j]).max())
        lo = 0.0 if x[:, j].min() >= 0 else -hi
        lsb = (hi - lo) / 2 ** BITS
        y[:, j] = adc(x[:, j] + lsb * rng.standard_normal(t.size), lo, hi)
        ranges.append((lo, hi))
    return t, u, y, ranges


def coverage(plant: str | Plant | None = None, trials: int = 20, first_seed: int = 0) -> dict:
    """Identify ``trials`` simulated rig records (seeds ``first_seed``...) and count how
    often the hidden values lie in the intervals.

    Returns
    -------
    dict
        ``trials``; ``covered``: trials with every fitted parameter in its simultaneous
        interval; ``marginal``: parameter-trials in their marginal interval, of
        ``parameter_trials``; ``z_rms``: per parameter and overall, the RMS of
        (ln p_hat - ln p) / sigma (1 for calibrated intervals); ``misfit``: the largest.
    """
    plant = get_plant(plant)
    covered, marginal, z, misfit = 0, 0, [], 0.0
    for seed in range(first_seed, first_seed + trials):
        hidden = hidden_params(plant, seed)
        res = identify(*rig_record(plant, hidden, seed)[:3], plant)
        truth = {n: float(getattr(hidden, n)) for n in res.fit}
        covered += res.covers(truth)
        marginal += sum(lo <= truth[n] <= hi for n, (lo, hi) in res.marginal.items())
        z.append([math.log(res.values[n] / truth[n]) / res.std_log[n] for n in res.fit])
        misfit = max(misfit, *res.misfit.values())
    z = np.array(z)
    return {"plant": plant.name, "trials": trials, "covered": covered, "marginal": marginal,
            "parameter_trials": z.size, "misfit": misfit,
            "z_rms": {**{n: float(v) for n, v in zip(res.fit, np.sqrt((z ** 2).mean(0)))},
                      "all": float(np.sqrt((z ** 2).mean()))}}


def columns(plant: Plant) -> tuple[str, ...]:
    """The columns a record must have: ``t``, ``u`` and the measured states' names."""
    return ("t", plant.input.name, *(plant.state[i].name for i in measured(plant)))


def record_csv(plant: Plant, t, u, y) -> str:
    """A record as CSV text (the columns of :func:`columns`, full precision)."""
    out = io.StringIO()
    out.write(",".join(columns(plant)) + "\n")
    for row in np.column_stack([t, u, y]):
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue()


def read_record(path, plant: str | Plant | None = None):
    """``(t, u, y)`` of a CSV record with a header naming :func:`columns` (others ignored).

    Raises
    ------
    ValueError
        A file that cannot be read or is not UTF-8, a missing column, a cell that is not a
        number, a short row (and, checked by ``identify.check_record``, what the fit
        refuses).
    """
    plant = get_plant(plant)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not UTF-8 text: {exc.reason} at byte {exc.start}") \
            from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ValueError(f"{str(path)!r} is empty: a header {','.join(columns(plant))} is needed")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in columns(plant) if c not in header]
    if missing:
        raise ValueError(f"{str(path)!r}: missing column(s) {', '.join(missing)} (has: "
                         f"{', '.join(header)})")
    idx = [header.index(c) for c in columns(plant)]
    data = np.empty((len(rows) - 1, len(idx)))
    for i, row in enumerate(rows[1:]):
        for j, k in enumerate(idx):
            try:
                data[i, j] = float(row[k])
            except (IndexError, ValueError):
                cell = row[k] if k < len(row) else "(missing)"
                raise ValueError(f"{str(path)!r} line {i + 2}, column {columns(plant)[j]}: "
                                 f"not a number: {cell!r}") from None
    return data[:, 0], data[:, 1], data[:, 2:]


def parameter_set(result: Identification) -> dict:
    """The identified parameter set: every parameter of the plant, by name."""
    return {"format": FORMAT, "plant": result.plant.name, "params": dict(result.values)}


def uncertainty_set(result: Identification) -> dict:
    """The uncertainty set: estimates, standard errors, the marginal and simultaneous
    intervals (also as relative errors from the declared values and from the estimate),
    the covariance of ln p, the held values, the noise and the layout."""
    nominal = dict(zip(result.plant.params.names, result.plant.params.defaults))
    return {
        "format": UNCERTAINTY_FORMAT, "plant": result.plant.name,
        "confidence": result.confidence, "fitted": list(result.fit),
        "estimate": {n: result.values[n] for n in result.fit},
        "std_log": result.std_log,
        "marginal": {n: list(v) for n, v in result.marginal.items()},
        "simultaneous": {n: list(v) for n, v in result.simultaneous.items()},
        "relative_to_declared": {n: [lo / nominal[n] - 1, hi / nominal[n] - 1]
                                 for n, (lo, hi) in result.simultaneous.items()},
        "relative_to_estimate": {n: [lo / result.values[n] - 1, hi / result.values[n] - 1]
                                 for n, (lo, hi) in result.simultaneous.items()},
        "covariance_log": result.cov_log.tolist(), "held": result.held,
        "noise": result.noise, "misfit": result.misfit,
        "fit": {"samples": result.samples, "segments": result.segments,
                "segment_s": result.segment_s, "substeps": result.substeps,
                "profiles": result.nfev},
    }


def sweep_spec(result: Identification, samples: int = 200) -> dict:
    """A sweep definition (``maglev-sym sweep --spec``) drawing the simulated plant's
    fitted parameters uniformly in the simultaneous box (relative to the declared
    values, as the sweeps' ``plant.NAME`` axes are)."""
    rel = uncertainty_set(result)["relative_to_declared"]
    return {"axes": {f"plant.{n}": {"uniform": list(v)} for n, v in rel.items()},
            "samples": int(samples)}


def write_sets(result: Identification, params_path, uncertainty_path, sweep_path=None) -> list:
    """Write the parameter set, the uncertainty set (and the sweep definition), atomically."""
    out = [atomic_write_text(params_path, _json(parameter_set(result))),
           atomic_write_text(uncertainty_path, _json(uncertainty_set(result)))]
    if sweep_path is not None:
        out.append(atomic_write_text(sweep_path, _json(sweep_spec(result))))
    return out


def _json(d: dict) -> str:
    return json.dumps(d, indent=2, allow_nan=False) + "\n"


def read_parameter_set(path):
    """The plant's parameter dataclass of a parameter set written by :func:`write_sets`.

    Raises
    ------
    ValueError
        Not a parameter set, an unknown plant, a missing or unknown name, a bad value.
    """
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read the parameter set {str(path)!r}: {exc}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT or not isinstance(d.get("params"), dict):
        raise ValueError(f"{str(path)!r} is not a {FORMAT}")
    plant = get_plant(d.get("plant"))
    if set(d["params"]) != set(plant.params.names):
        raise ValueError(f"{str(path)!r}: the parameters must be {', '.join(plant.params.names)}")
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in d["params"].values()):
        raise ValueError(f"{str(path)!r}: every parameter value must be a finite number")
    return plant_params_class(plant)(**d["params"])
