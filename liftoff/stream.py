"""Long lift simulations integrated in chunks and written to the CSV as they go.

:func:`liftoff.simulate` holds every output sample (states, 28 outputs, then the CSV
text and the figures: about 3 kB per sample), so ``liftoff simulate --t-end 1e5`` at
1 kHz would need 300 GB.  :func:`stream_csv` integrates the same model with the same
integrator and tolerances over ``chunk_samples`` output samples at a time, from the last
state of the previous chunk, evaluates the outputs of that chunk, checks them finite,
appends their rows to the open CSV and drops them: memory is O(chunk), whatever the
horizon.  ``liftoff simulate`` switches to it when the in-memory estimate exceeds the
memory budget (:mod:`crane_core.budget`); it streams inside the output transaction
(:func:`crane_core.io.write_transaction`), so a failure or a signal mid-stream still
leaves nothing behind, and a chunk with a non-finite value raises
:class:`StreamFailure` before any of its rows is written.

The rows are those :meth:`liftoff.result.LiftResult.to_csv` writes (same columns, same
format).  With CVODES the first chunk is integrated exactly as :func:`liftoff.simulate`
integrates it (same output times, the hoist clock offset by exactly 0), so its rows equal
the in-memory run's (IDAS: within the tolerance, 1.4e-6 m on the paper case); each
later chunk restarts the integrator from the stored state, which changes the step
sequence and therefore the values within the integration tolerance.  Event-located
metrics (lift-off, dense peaks, the contact timeline) need the whole record and are not
computed; the streamed ``metrics.json`` holds sampled running maxima, marked as such.
"""

from __future__ import annotations

import logging
import math
import time

import casadi as ca
import numpy as np

from crane_core import signals
from .params import LiftScenario

__all__ = ["stream_csv", "StreamFailure", "STREAM_CHUNK_SAMPLES", "STREAM_SAMPLE_BYTES",
           "STREAM_SAMPLE_SECONDS", "STREAM_CSV_ROW_BYTES"]

log = logging.getLogger(__name__)

STREAM_CHUNK_SAMPLES = 50_000
"""Output samples integrated and written per chunk (the largest chunk used)."""

STREAM_SAMPLE_BYTES = 1200.0
"""Memory held per sample of a chunk (states, outputs, the CSV block), bytes; measured
with tracemalloc on the paper case: 750-800 B per sample (chunks of 1000 and 4000
samples: 0.80 and 3.0 MB peak), against 920 B per sample for the whole record in memory
without the figures (11 MB for 12 s at 1 kHz)."""

STREAM_SAMPLE_SECONDS = 6e-5
"""Wall time per output sample of a streamed run (integration, outputs, CSV text), s;
measured on the paper case at 1 kHz on the loaded 2-core machine: 4.5e-5 s, most of it
formatting the 18 CSV cells (``%.9g``)."""

STREAM_CSV_ROW_BYTES = 200.0
"""Size of one CSV row (18 columns of ``%.9g``), bytes, for the disk-space check."""


class StreamFailure(RuntimeError):
    """The integrator failed (or produced a non-finite state) during a streamed run."""

    def __init__(self, message: str, t: float):
        super().__init__(message)
        self.t = t


_CHUNKS: dict = {}


def _chunk_integrator(model, method: str, n: int, step: float, opts: dict):
    """Integrator over ``n`` output intervals of ``step`` from a start time ``t0`` given
    as its parameter: the model's ODE with ``t = t0 + tau``, outputs at
    ``tau = k step``, k = 1..n (the products ``k * step`` of ``numpy.linspace``, so
    with ``t0 = 0`` the grid and the arithmetic are those of :func:`liftoff.simulate`).
    Built once per (model, method, n, step, options)."""
    key = (id(model), method, n, step, tuple(sorted(opts.items())))
    hit = _CHUNKS.get(key)
    if hit is None or hit[0] is not model:
        dae = model.dae
        tau = ca.SX.sym("tau")
        t0 = ca.SX.sym("t0")
        ode = ca.substitute(dae["ode"], dae["t"], t0 + tau)
        grid = [k * step for k in range(1, n + 1)]
        integ = ca.integrator("liftoff_chunk", method,
                              {"t": tau, "x": dae["x"], "p": t0, "ode": ode}, 0.0, grid, opts)
        if len(_CHUNKS) > 8:
            _CHUNKS.clear()
        hit = (model, integ)
        _CHUNKS[key] = hit
    return hit[1]


_ROWS_PER_WRITE = 1000


def _write_rows(fh, block: np.ndarray) -> None:
    """The rows of ``block`` as ``numpy.savetxt(fh, block, delimiter=",", fmt="%.9g")``
    writes them (the same text), formatted 1000 rows per ``%`` operation instead of one:
    25 % faster, with the temporaries bounded by the 1000 rows."""
    row = ",".join(["%.9g"] * block.shape[1]) + "\n"
    for i in range(0, block.shape[0], _ROWS_PER_WRITE):
        part = block[i:i + _ROWS_PER_WRITE]
        fh.write((row * part.shape[0]) % tuple(part.ravel().tolist()))


class _Running:
    """Sampled running maxima over the chunks (no whole record needed)."""

    def __init__(self):
        self.v = {"max_tilt_deg": 0.0, "max_hoist_angle_deg": 0.0,
                  "peak_rigging_tension_sampled_N": 0.0,
                  "peak_rigging_tension_sampled_time_s": None,
                  "peak_hoist_tension_sampled_N": 0.0, "peak_hoist_tension_sampled_time_s": None,
                  "peak_ground_force_sampled_N": 0.0, "peak_ground_force_sampled_time_s": None,
                  "last_sampled_contact_time_s": None}

    def _peak(self, name, values, t):
        k = int(np.argmax(values))
        if values[k] > self.v[name]:
            self.v[name] = float(values[k])
            self.v[name[:-2] + "_time_s"] = float(t[k])

    def update(self, t, s):
        v = self.v
        v["max_tilt_deg"] = max(v["max_tilt_deg"], math.degrees(np.max(np.abs(s["tilt"]))))
        v["max_hoist_angle_deg"] = max(v["max_hoist_angle_deg"],
                                       math.degrees(np.max(np.abs(s["hoist_angle"]))))
        self._peak("peak_rigging_tension_sampled_N", np.fmax(s["rigging_1"], s["rigging_2"]), t)
        self._peak("peak_hoist_tension_sampled_N", s["hoist_tension"], t)
        self._peak("peak_ground_force_sampled_N", np.fmax(s["normal_c"], s["normal_d"]), t)
        touch = np.flatnonzero((s["corner_c_y"] <= 0.0) | (s["corner_d_y"] <= 0.0))
        if touch.size:
            v["last_sampled_contact_time_s"] = float(t[touch[-1]])


def stream_csv(scenario: LiftScenario, t_end: float, fh, output_rate_hz: float = 1000.0,
               method: str = "cvodes", chunk_samples: int = STREAM_CHUNK_SAMPLES,
               rtol: float | None = None, atol: float | None = None) -> dict:
    """Simulate ``scenario`` over ``[0, t_end]`` and write the CSV rows to the text file
    ``fh`` chunk by chunk; returns the streamed metrics (a JSON-ready dict).

    The output grid is :func:`liftoff.simulate`'s (``round(t_end * rate) + 1`` equally
    spaced samples from 0 to ``t_end``).  ``method`` is ``"cvodes"`` or ``"idas"``.
    Raises :class:`StreamFailure` when the integrator fails or a state is not finite (no
    row of that chunk is written; the caller's transaction discards the file).
    """
    from crane_core.io import require_finite

    from .dynamics import OUTPUT_NAMES
    from .model import build_model
    from .result import CSV_COLUMNS
    from .simulate import _compiled, _outputs

    if method not in ("cvodes", "idas"):
        raise ValueError(f"method = {method!r}: streaming needs cvodes or idas")
    if not (isinstance(chunk_samples, int) and chunk_samples >= 1):
        raise ValueError(f"chunk_samples = {chunk_samples!r} must be an integer >= 1")
    t_wall = time.perf_counter()
    rtol = scenario.solver.rtol if rtol is None else rtol
    atol = scenario.solver.atol if atol is None else atol
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000, "print_stats": False}
    if scenario.solver.max_step is not None:
        opts["max_step_size"] = scenario.solver.max_step
    if method == "cvodes":
        opts["max_order"] = 5
    model = build_model(scenario)
    n_total = int(round(t_end * output_rate_hz))
    if n_total < 1:
        raise ValueError(f"t_end * output_rate_hz = {t_end * output_rate_hz:g} must give at "
                         "least one output interval")
    step = t_end / n_total                       # numpy.linspace's step
    names = [c for c, _, _ in CSV_COLUMNS]
    fh.write(",".join(names) + "\n")
    running = _Running()
    s = np.array(model.s0, dtype=float)
    k0, chunks = 0, 0
    # CVODES on the compiled model when simulate() would use it (the same driver, so the
    # first chunk's rows are the in-memory run's), else CasADi's integrator
    cm = _compiled(model, method, None, t_end)
    while k0 < n_total:
        n = min(chunk_samples, n_total - k0)
        t = (k0 + np.arange(1, n + 1)) * step
        if k0 + n == n_total:
            t[-1] = t_end
        if cm is not None:
            xf, ok, msg, _ = cm.integrate(k0 * step, s, t, rtol, atol,
                                          scenario.solver.max_step, opts["max_num_steps"],
                                          opts["max_order"])
            if not ok:
                bad = np.flatnonzero(~np.isfinite(xf).all(axis=1))
                at = float(t[bad[0]]) if bad.size else float(t[-1])
                raise StreamFailure(f"{method} failed near t = {at:.6g} s: {msg}", at)
        else:
            integ = _chunk_integrator(model, method, n, step, opts)
            xf = np.full((n, s.size), np.nan)          # column-major (nx, n) for CasADi
            buf, run = integ.buffer()
            x0 = np.ascontiguousarray(s)
            p = np.array([k0 * step])
            buf.set_arg(0, memoryview(x0))
            buf.set_arg(2, memoryview(p))
            buf.set_res(0, memoryview(xf))
            try:
                run()
            except RuntimeError as exc:
                bad = np.flatnonzero(~np.isfinite(xf).all(axis=1))
                at = float(t[bad[0]]) if bad.size else float(t[-1])
                raise StreamFailure(f"{method} failed near t = {at:.6g} s: {exc}",
                                    at) from None
        if k0 == 0:
            xf = np.vstack([s[None, :], xf])
            t = np.concatenate([[0.0], t])
        if not np.isfinite(xf).all():
            at = float(t[np.flatnonzero(~np.isfinite(xf).all(axis=1))[0]])
            raise StreamFailure(f"{method}: state not finite at t = {at:.6g} s", at)
        Y = cm.outputs(t, xf) if cm is not None else _outputs(model, t, xf)
        series = {nm: Y[:, i] for i, nm in enumerate(OUTPUT_NAMES)}
        block = np.column_stack([t if src is None else series[src] * sc
                                 for _, src, sc in CSV_COLUMNS])
        require_finite(names, block, "liftoff.csv")   # nothing NaN is ever written
        _write_rows(fh, block)
        running.update(t, series)
        s = xf[-1].copy()
        k0 += n
        chunks += 1
        del xf, Y, series, block
        signals.check_interrupted()
    wall = time.perf_counter() - t_wall
    log.info("streamed %d samples in %d chunks, %.2f s wall", n_total + 1, chunks, wall)
    return {**running.v, "t_end_s": float(t_end), "method": method, "success": True,
            "control": scenario.control.mode, "samples": n_total + 1, "chunks": chunks,
            "chunk_samples": int(min(chunk_samples, n_total)), "streamed": True,
            "sampled": True, "wall_time_s": round(wall, 3),
            "note": ("streamed run: running maxima over the output samples (not located "
                     "between samples); lift-off, slide, impacts and the contact timeline "
                     "need the whole record (a shorter --t-end, in memory)")}
