"""The global NLP of N stages, assembled from the block functions of :mod:`.stages`.

Variables in stage order ``w_0, ..., w_{N-1}, x_N`` (``w_k = [x_k, u_k]``); rows in stage
order ``[gap_0, path_0, start rows], [gap_1, path_1], ..., [gap_{N-1}, path_{N-1}], [end
rows]``, the layout FATROP's ``structure_detection="manual"`` expects (``nx, nu, ng`` per
stage).  The NLP's derivative functions are *assembled*, not derived: each block's Jacobian
and Lagrangian-Hessian nonzeros are computed by the (compiled) block functions, mapped over
the stages, and scattered into the global sparse matrices by one constant sparse matrix
(duplicates, where blocks share variables, are summed).  The functions are handed to the
solver through CasADi's function cache (``nlp_jac_g``, ``nlp_hess_l`` ...), so the solver
does no symbolic differentiation.
"""

from __future__ import annotations

import math

import numpy as np

from laydown_opt.planner.stages import (END_ROWS, START_ROWS, Structure, interval_point_rows,
                                        interval_start_rows, point_rows, velocity_hull_rows)


class Layout:
    """Index bookkeeping of the stage-ordered NLP (no CasADi)."""

    def __init__(self, s: Structure, N: int):
        self.s, self.N = s, N
        nx, nw = s.nx, s.nx + 2
        self.nx, self.nw = nx, nw
        self.n_var = N * nw + nx
        self.x_index = np.array([k * nw + np.arange(nx) for k in range(N)] +
                                [N * nw + np.arange(nx)])          # (N+1, nx)
        self.u_index = np.array([k * nw + nx + np.arange(2) for k in range(N)])  # (N, 2)
        self.pt = point_rows(s)  # the start block's rows at t = 0
        self.pt_int = interval_point_rows(s)  # at each collocation point of an interval
        npt = len(self.pt)
        d = s.degree
        self.path_spec = self.pt_int * d + interval_start_rows(s) + velocity_hull_rows(s)
        self.n_path = len(self.path_spec)
        self.gap_rows = np.zeros((N, nx), int)
        self.path_rows = np.zeros((N, self.n_path), int)
        self.start_rows = None
        r = 0
        for k in range(N):
            self.gap_rows[k] = r + np.arange(nx)
            r += nx
            self.path_rows[k] = r + np.arange(self.n_path)
            r += self.n_path
            if k == 0:
                self.start_rows = r + np.arange(npt + len(START_ROWS))
                r += npt + len(START_ROWS)
        self.end_rows = r + np.arange(len(END_ROWS))
        r += len(END_ROWS)
        self.n_g = r
        names = np.empty(r, dtype=object)
        lo, hi = np.zeros(r), np.zeros(r)
        names[self.gap_rows.ravel()] = "dynamics"
        for j, (nm, a, b) in enumerate(self.path_spec):
            names[self.path_rows[:, j]] = nm
            lo[self.path_rows[:, j]], hi[self.path_rows[:, j]] = a, b
        for j, (nm, a, b) in enumerate(self.pt):
            i = self.start_rows[j]
            names[i], lo[i], hi[i] = nm, a, b
        names[self.start_rows[npt:]] = START_ROWS
        names[self.end_rows] = END_ROWS
        # phi_max is not imposed at the very last point (phi = phi_end there: degenerate)
        last_phi = [j for j, (nm, _, _) in enumerate(self.pt_int * d) if nm == "phi_max"][-1]
        hi[self.path_rows[N - 1, last_phi]] = math.inf
        self.names, self.lbg, self.ubg = names, lo, hi
        self.row_interval = np.full(r, -1)
        for k in range(N):
            self.row_interval[self.path_rows[k]] = k
        self.row_interval[self.start_rows[:npt]] = 0
        self.nx_stage = [nx] * (N + 1)
        self.nu_stage = [2] * N + [0]
        self.ng_stage = ([self.n_path + npt + len(START_ROWS)] + [self.n_path] * (N - 1)
                         + [len(END_ROWS)])
        self.i_sigma = int(self.x_index[0, 6])
        self.i_z = int(self.x_index[0, 7])

    def rows_of(self, family: str) -> np.ndarray:
        return np.flatnonzero(self.names == family)


def _nz_of(mx, nnz):
    import casadi as ca

    return ca.sparsity_cast(mx, ca.Sparsity.dense(nnz, 1))


def assemble(lay: Layout, fns: dict, solver: str):
    """(nlp dict, cache dict of nlp_* functions) for ``nlpsol``."""
    import casadi as ca

    N, nw = lay.N, lay.nw
    n_p = fns["interval_fg"].size1_in(1)
    X = ca.MX.sym("x", lay.n_var)
    P = ca.MX.sym("p", n_p)
    lf = ca.MX.sym("lam_f")
    LG = ca.MX.sym("lam_g", lay.n_g)
    # local variable indices of each block instance
    v_int = np.hstack([np.hstack([k * nw + np.arange(nw) for k in range(N)]).reshape(N, nw),
                       lay.x_index[1:]]).T  # (2 nx + 2, N)
    v_start = (np.arange(nw)).reshape(-1, 1)
    v_end = lay.x_index[N].reshape(-1, 1)
    r_int = np.hstack([lay.gap_rows, lay.path_rows]).T
    r_start = lay.start_rows.reshape(-1, 1)
    r_end = lay.end_rows.reshape(-1, 1)
    blocks = [("interval", v_int, r_int), ("start", v_start, r_start), ("end", v_end, r_end)]

    def call(name, vidx, extra=()):
        n = vidx.shape[1]
        V = ca.reshape(X[vidx.ravel(order="F").tolist()], vidx.shape[0], n)
        f = fns[name]
        if n == 1:
            return f(V, P, *extra)
        return f.map(n)(V, P, *extra)

    f_parts, g_parts, g_rows = [], [], []
    for b, vidx, ridx in blocks:
        fv, gv = call(f"{b}_fg", vidx)
        f_parts.append(ca.sum2(fv))
        g_parts.append(ca.vec(gv))
        g_rows.append(ridx.ravel(order="F"))
    order = np.concatenate(g_rows)
    perm = np.empty_like(order)
    perm[order] = np.arange(order.size)
    F = ca.sum1(ca.vertcat(*f_parts))
    Gv = ca.vertcat(*g_parts)[perm.tolist()]

    def scatter(parts, trip_r, trip_c, shape, triu=False):
        r, c = np.concatenate(trip_r), np.concatenate(trip_c)
        keep = (r <= c) if triu else np.ones(r.size, bool)
        src = np.flatnonzero(keep)
        # the nonzeros of the global matrix in compressed-column order (column, then row)
        # and, for each kept triplet, the nonzero it is summed into (duplicates share one);
        # numpy instead of a dict of 40k tuples: the build of N = 100 was 0.4 s of 0.6 s here
        key = c[keep].astype(np.int64) * shape[0] + r[keep]
        uniq, dst = np.unique(key, return_inverse=True)
        ur, uc = uniq % shape[0], uniq // shape[0]
        colind = np.searchsorted(uc, np.arange(shape[1] + 1))
        sp = ca.Sparsity(shape[0], shape[1], colind.tolist(), ur.tolist())
        # one entry per kept triplet: column src (ascending), row dst
        mcol = np.concatenate([[0], np.cumsum(keep)])
        M = ca.DM(ca.Sparsity(uniq.size, r.size, mcol.tolist(), dst.ravel().tolist()),
                  np.ones(src.size))
        nz = ca.mtimes(M, ca.vertcat(*parts))
        return ca.sparsity_cast(nz, sp)

    # Jacobian of g
    jp, jr, jc = [], [], []
    for b, vidx, ridx in blocks:
        fj = fns[f"{b}_jac"]
        sp = fj.sparsity_out(0)
        lr, lc = (np.asarray(a) for a in sp.get_triplet())
        Jb = call(f"{b}_jac", vidx)
        n = vidx.shape[1]
        jp.append(_nz_of(Jb, sp.nnz() * n))
        jr.append(ridx[lr, :].ravel(order="F"))
        jc.append(vidx[lc, :].ravel(order="F"))
    J = scatter(jp, jr, jc, (lay.n_g, lay.n_var))
    # gradient of f (dense, blocks summed)
    gp, gr = [], []
    for b, vidx, _ in blocks:
        gp.append(ca.vec(call(f"{b}_grad", vidx)))
        gr.append(vidx.ravel(order="F"))
    Gf = scatter(gp, gr, [np.zeros(vidx.size, int) for _, vidx, _ in blocks],
                 (lay.n_var, 1))
    Gf = ca.densify(Gf)
    # Hessian of the Lagrangian
    hp, hr, hc, lp = [], [], [], []
    for b, vidx, ridx in blocks:
        fh = fns[f"{b}_hess"]
        sp = fh.sparsity_out(0)
        lr, lc = (np.asarray(a) for a in sp.get_triplet())
        n = vidx.shape[1]
        lam = ca.reshape(LG[ridx.ravel(order="F").tolist()], ridx.shape[0], n)
        Hb, Lb = call(f"{b}_hess", vidx, (lf, lam))
        hp.append(_nz_of(Hb, sp.nnz() * n))
        hr.append(vidx[lr, :].ravel(order="F"))
        hc.append(vidx[lc, :].ravel(order="F"))
        lp.append(ca.vec(Lb))
    H = scatter(hp, hr, hc, (lay.n_var, lay.n_var), triu=(solver == "ipopt"))
    # gradient of the Lagrangian lam_f f + lam_g' g, summed from the blocks' own (the
    # Hessian blocks return it): J' lam from the assembled Jacobian cost a second Jacobian
    # evaluation in every FATROP Hessian call
    grad_gamma = ca.densify(scatter(lp, gr, [np.zeros(vidx.size, int)
                                             for _, vidx, _ in blocks], (lay.n_var, 1)))
    cache = {
        "nlp_f": ca.Function("nlp_f", [X, P], [F], ["x", "p"], ["f"]),
        "nlp_g": ca.Function("nlp_g", [X, P], [Gv], ["x", "p"], ["g"]),
        "nlp_jac_g": ca.Function("nlp_jac_g", [X, P], [Gv, J], ["x", "p"], ["g", "jac_g_x"]),
        "nlp_grad": ca.Function("nlp_grad", [X, P, lf, LG],
                                [F, Gv, grad_gamma, ca.MX(0, 0)],
                                ["x", "p", "lam_f", "lam_g"],
                                ["f", "g", "grad_gamma_x", "grad_gamma_p"]),
    }
    if solver == "ipopt":
        cache["nlp_grad_f"] = ca.Function("nlp_grad_f", [X, P], [F, Gf], ["x", "p"],
                                          ["f", "grad_f_x"])
        cache["nlp_hess_l"] = ca.Function("nlp_hess_l", [X, P, lf, LG], [H],
                                          ["x", "p", "lam_f", "lam_g"],
                                          ["triu_hess_gamma_x_x"])
    else:
        cache["nlp_grad_f"] = ca.Function("nlp_grad_f", [X, P], [Gf], ["x", "p"],
                                          ["grad_f_x"])
        cache["nlp_hess_l"] = ca.Function("nlp_hess_l", [X, P, lf, LG], [grad_gamma, H],
                                          ["x", "p", "lam_f", "lam_g"],
                                          ["grad_gamma_x", "hess_gamma_x_x"])
    nlp = {"x": X, "p": P, "f": F, "g": Gv}
    return nlp, cache
