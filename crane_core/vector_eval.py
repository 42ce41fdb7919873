"""Evaluate a scalar CasADi SX function at many points at once with numpy (used by
``liftoff`` for its outputs and by ``laydown_opt`` for the verifier's force replays).

``LiftResult`` needs the model's outputs (about 300 scalar operations) at every output
sample: 30001 samples for 30 s at 1 kHz.  CasADi's mapped function runs its virtual
machine once per sample (about 2 us each, 60 ms in all on the paper case); here the
same instruction list is translated once, per function, into straight-line numpy code
that runs each instruction on all samples at once (one ufunc call per instruction), so
the cost per sample is a few ns and the Python overhead is per instruction, not per
sample.  No C compiler is needed.

The translation reads the function's own algorithm (``instruction_id``,
``instruction_input``, ``instruction_output``, ``instruction_constant``), so it
evaluates exactly the expression CasADi evaluates, with the same IEEE operations
(elementary functions may differ from the C library's in the last bit).  An
instruction outside the supported set raises :class:`Unsupported` at translation
time; callers then fall back to CasADi's map.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["VectorisedFunction", "Unsupported"]


class Unsupported(ValueError):
    """The function uses an operation the translator does not know."""


def _op(name):
    return getattr(ca, name, None)


# one operand: numpy expression on "{0}"
_UNARY = {
    "OP_ASSIGN": "{0}", "OP_NEG": "-{0}", "OP_SQ": "{0} * {0}", "OP_TWICE": "2.0 * {0}",
    "OP_INV": "1.0 / {0}", "OP_SQRT": "np.sqrt({0})", "OP_SIN": "np.sin({0})",
    "OP_COS": "np.cos({0})", "OP_TAN": "np.tan({0})", "OP_EXP": "np.exp({0})",
    "OP_LOG": "np.log({0})", "OP_FABS": "np.fabs({0})", "OP_TANH": "np.tanh({0})",
    "OP_ATAN": "np.arctan({0})", "OP_ASIN": "np.arcsin({0})", "OP_ACOS": "np.arccos({0})",
    "OP_SINH": "np.sinh({0})", "OP_COSH": "np.cosh({0})", "OP_ASINH": "np.arcsinh({0})",
    "OP_ACOSH": "np.arccosh({0})", "OP_ATANH": "np.arctanh({0})",
    "OP_FLOOR": "np.floor({0})", "OP_CEIL": "np.ceil({0})", "OP_SIGN": "np.sign({0})",
    "OP_NOT": "np.equal({0}, 0.0) * 1.0", "OP_EXPM1": "np.expm1({0})",
    "OP_LOG1P": "np.log1p({0})",
}
# two operands "{0}", "{1}"
_BINARY = {
    "OP_ADD": "{0} + {1}", "OP_SUB": "{0} - {1}", "OP_MUL": "{0} * {1}",
    "OP_DIV": "{0} / {1}", "OP_POW": "np.power({0}, {1})",
    "OP_CONSTPOW": "np.power({0}, {1})", "OP_FMAX": "np.fmax({0}, {1})",
    "OP_FMIN": "np.fmin({0}, {1})", "OP_ATAN2": "np.arctan2({0}, {1})",
    "OP_HYPOT": "np.hypot({0}, {1})", "OP_COPYSIGN": "np.copysign({0}, {1})",
    "OP_FMOD": "np.fmod({0}, {1})",
    "OP_LT": "np.less({0}, {1}) * 1.0", "OP_LE": "np.less_equal({0}, {1}) * 1.0",
    "OP_EQ": "np.equal({0}, {1}) * 1.0", "OP_NE": "np.not_equal({0}, {1}) * 1.0",
    "OP_AND": "np.logical_and({0}, {1}) * 1.0", "OP_OR": "np.logical_or({0}, {1}) * 1.0",
    # x ? y : 0, exactly zero when x is false even if y is not finite (as CasADi)
    "OP_IF_ELSE_ZERO": "np.where(np.not_equal({0}, 0.0), {1}, 0.0)",
}
_BOOLEAN = {_op(k) for k in ("OP_NOT", "OP_LT", "OP_LE", "OP_EQ", "OP_NE", "OP_AND", "OP_OR")
            if _op(k) is not None}
_UNARY_ID = {_op(k): v for k, v in _UNARY.items() if _op(k) is not None}
_BINARY_ID = {_op(k): v for k, v in _BINARY.items() if _op(k) is not None}


def _ifz(c, y):
    """``c ? y : 0`` for ``c`` in {0.0, 1.0}: a product, which is only wrong where ``y`` is
    not finite (0 * inf is NaN, CasADi gives 0); those few entries are redone."""
    r = c * y
    if not np.isfinite(r).all():
        r = np.where(np.not_equal(c, 0.0), y, 0.0)
    return r


class VectorisedFunction:
    """``fn`` (an SX :class:`casadi.Function` with dense inputs and outputs) on many points.

    ``vf(*inputs)`` takes, per input of ``fn``, an array of shape ``(nnz_in, n)`` (a row
    per nonzero; a 1-D array of length ``n`` for a scalar input) and returns the outputs
    as one array of shape ``(n, sum of nnz_out)``, the outputs' nonzeros side by side
    (column-major: each output's column is contiguous).  ``out``, if given, must be a
    column-major ``(n, sum of nnz_out)`` array (the transpose of a C-ordered one).
    """

    def __init__(self, fn: ca.Function):
        if not fn.is_a("SXFunction"):
            raise Unsupported(f"{fn.name()} is not an SX function")
        self.name = fn.name()
        self.n_in = fn.n_in()
        offsets = np.cumsum([0] + [fn.nnz_out(i) for i in range(fn.n_out())])
        self.n_out = int(offsets[-1])
        lines = [f"def _vf({', '.join(f'a{i}' for i in range(self.n_in))}, Y):"]
        boolean = set()             # registers holding 0.0 / 1.0 (results of comparisons)
        for k in range(fn.n_instructions()):
            op = fn.instruction_id(k)
            i_in, i_out = fn.instruction_input(k), fn.instruction_output(k)
            if op == ca.OP_IF_ELSE_ZERO and i_in[0] in boolean:
                # c in {0, 1}: c * y is c ? y : 0 wherever y is finite (_ifz fixes the rest)
                lines.append(f"    w{i_out[0]} = _ifz(w{i_in[0]}, w{i_in[1]})")
                boolean.discard(i_out[0])
                continue
            if op == ca.OP_INPUT:
                lines.append(f"    w{i_out[0]} = a{i_in[0]}[{i_in[1]}]")
            elif op == ca.OP_OUTPUT:
                lines.append(f"    Y[{int(offsets[i_out[0]]) + i_out[1]}] = w{i_in[0]}")
            elif op == ca.OP_CONST:
                c = float(fn.instruction_constant(k))
                lit = repr(c) if np.isfinite(c) else ("np.nan" if np.isnan(c) else
                                                      ("np.inf" if c > 0 else "-np.inf"))
                lines.append(f"    w{i_out[0]} = {lit}")
            elif op in _UNARY_ID:
                lines.append(f"    w{i_out[0]} = " + _UNARY_ID[op].format(f"w{i_in[0]}"))
            elif op in _BINARY_ID:
                lines.append(f"    w{i_out[0]} = " + _BINARY_ID[op].format(f"w{i_in[0]}",
                                                                         f"w{i_in[1]}"))
            else:
                raise Unsupported(f"{fn.name()}: CasADi operation {op} is not translated")
            if op != ca.OP_OUTPUT:
                (boolean.add if op in _BOOLEAN else boolean.discard)(i_out[0])
        lines.append("    return Y")
        src = "\n".join(lines)
        scope = {"np": np, "_ifz": _ifz}
        exec(compile(src, f"<vectorised {self.name}>", "exec"), scope)  # noqa: S102
        self._fn = scope["_vf"]
        self.source = src

    BLOCK = 4096
    """Samples per block: the temporaries of one block (16 kB each) stay in the cache and
    come from the allocator's free list (whole-grid temporaries of 240 kB are fresh pages
    each time, which costs more than the arithmetic); measured on the paper case at 1 kHz:
    512: 71 ms, 2048: 31 ms, 4096: 24 ms, 8192: 26 ms, one block: 35 ms of CPU, against
    76 ms for CasADi's map."""

    def __call__(self, *inputs, out: np.ndarray | None = None) -> np.ndarray:
        args = [np.atleast_2d(np.asarray(a, dtype=float)) for a in inputs]
        n = args[0].shape[1]
        # one contiguous row per output (column writes into an (n, k) array are strided)
        Yt = np.empty((self.n_out, n)) if out is None else out.T
        b = self.BLOCK
        with np.errstate(all="ignore"):
            for i0 in range(0, n, b):
                i1 = min(n, i0 + b)
                self._fn(*[a[:, i0:i1] for a in args], Yt[:, i0:i1])
        return Yt.T
