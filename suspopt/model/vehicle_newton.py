"""Newton for the whole car with its linear algebra by blocks.

The Jacobian of the whole car's residual (docs/model.md, "Whole car") is bordered block diagonal:
the rows of a corner and of its axle's other corner (the anti-roll bar couples them) depend on
that axle's states and wheel loads and on the border, the body's five unknowns and ay, while the
border's rows (the five balances and the family's row e.w = p) depend on everything. A sparse QR of
the whole fills in completely (those rows couple every column) and was most of a Newton
iteration's cost. Here each axle's block A is eliminated in the graph (``lu_solve``, its rows in
the order of threshold partial pivoting at a design state, so it is symbolic and compiled with the
rest),
which leaves a Schur complement of the border's size (6 x 6), solved with partial pivoting in the
expression too (``pivoted_solve``): it is where the system can turn singular (at the grip limit's
fold, where the family's row keeps it regular).

:class:`BlockNewton` runs Newton on every column of a batch: each iteration of every column still
iterating is one call of the compiled ``iterate`` mapped over them, the step and the family's
tangent from one elimination. The tests on the residual and the step are ``fast_newton``'s. A
column whose elimination meets a pivot below PIVOT_FLOOR of its block's largest entry at its start
(the pivot order does not fit that state) is solved again by the graph's ``fast_newton`` and its QR.
"""

from __future__ import annotations

import numpy as np

from suspopt.core import maths as m

PIVOT_FLOOR = 1e-10  # a pivot below this share of its block's largest entry: solve by QR instead
STRUCTURAL_FLOOR = 1e-3  # the pattern's pivot order serves a design whose pivots are at least this share


class BlockNewton:
    """The block structure of a :class:`~suspopt.model.vehicle.VehicleGraph`'s Jacobian and the two
    compiled functions Newton runs on; None from :meth:`of` where the Jacobian has no such
    structure.

    - ``iterate``: (w, e, p, hp) -> (the inf-norm of the family's residual g, J^-1 g, J^-1 u, the
      smallest pivot of the axles' eliminations over its block's largest entry), u the unit
      vector of the family's row;
    - ``finish``: (w, dw/dp, hp) -> (OUT, the residual's inf-norm, dRATES/dp).
    """

    def __init__(self, graph, blocks, orders, rate_rows):
        nw = graph._w
        (self.rows_f, self.cols_f), (self.rows_r, self.cols_r), (self.rows_b, self.cols_b) = blocks
        w, e, p, res, out, g, jac = graph._family
        u = np.eye(nw)[-1]
        rhs = m.horzcat(g, m.DM(u))
        nb = len(self.cols_b)
        quality = []
        solved = []
        axles = ((self.rows_f, self.cols_f), (self.rows_r, self.cols_r))
        for (rows, cols), order in zip(axles, orders, strict=True):
            a = jac[rows, cols]
            x, piv = m.lu_solve(a, m.horzcat(jac[rows, self.cols_b], rhs[rows, :]), order, pivots=True)
            solved.append((x, jac[self.rows_b, cols]))
            quality.append(m.mmin(m.fabs(piv)) / m.mmax(m.fabs(a)))
        schur = jac[self.rows_b, self.cols_b] - sum(c @ x[:, :nb] for x, c in solved)
        right = rhs[self.rows_b, :] - sum(c @ x[:, nb:] for x, c in solved)
        border = m.pivoted_solve(m.densify(schur), m.densify(right))  # pivoting: the fold is here
        parts = {}
        for (x, _), cols in zip(solved, (self.cols_f, self.cols_r), strict=True):
            parts.update(zip(cols, m.vertsplit(x[:, nb:] - x[:, :nb] @ border), strict=True))
        parts.update(zip(self.cols_b, m.vertsplit(border), strict=True))
        both = m.densify(m.vertcat(*[parts[i] for i in range(nw)]))  # (J^-1 g, J^-1 u) in w's order
        column = [m.norm_inf(g), both[:, 0], both[:, 1], m.fmin(*quality)]
        x = m.sym("x", 2 * nw + 1 + graph.n_hp)  # (w, e, p, hp)
        iterate = m.substitute(m.vertcat(*column), m.vertcat(w, e, p, graph.hp), x)
        fns = [m.Function("vehicle_block_iterate", [x], [iterate], {"cse": True})]
        rates = m.vertcat(*[out[i] for i in rate_rows])
        y = m.sym("y", 2 * nw + graph.n_hp)  # (w, dw/dp, hp)
        finish = m.densify(m.vertcat(out, m.norm_inf(res), m.jacobian(rates, w) @ y[nw : 2 * nw]))
        finish = m.substitute(finish, m.vertcat(w, graph.hp), m.vertcat(y[:nw], y[2 * nw :]))
        fns.append(m.Function("vehicle_block_finish", [y], [finish], {"cse": True}))
        self.functions = dict(zip(("iterate", "finish"), fns, strict=True))

    @staticmethod
    def blocks(graph, wheels, n_body):
        """((rows, columns) of the front axle, of the rear, of the border) of the graph's Jacobian,
        or None where it is not bordered block diagonal; ``wheels`` its corners' names, front pair
        first, ``n_body`` the body's unknowns (first in z)."""
        nu = graph.n_unknowns
        sizes = [graph._corner_of(w).state_size for w in wheels]
        rows, start = [], 0
        for size in sizes:  # a corner's rows: its closure, ground contact and held coordinate
            rows.append(list(range(start, start + size + 1)))
            start += size + 1
        states = [list(range(a, a + n)) for a, n in zip(graph._starts, sizes, strict=True)]
        loads = [nu - 4 + i for i in range(4)]
        front = (rows[0] + rows[1], states[0] + states[1] + loads[:2])
        rear = (rows[2] + rows[3], states[2] + states[3] + loads[2:])
        border = (list(range(start, nu + 1)), list(range(n_body)) + [nu])
        if len(border[0]) != len(border[1]) or any(len(r) != len(c) for r, c in (front, rear)):
            return None
        pattern = np.array(graph._jacobian.sparsity_out(0), dtype=bool)
        if pattern[np.ix_(front[0], rear[1])].any() or pattern[np.ix_(rear[0], front[1])].any():
            return None
        return front, rear, border

    @staticmethod
    def orders(blocks, jacobian, pattern) -> tuple:
        """The pivot orders of the two axles' blocks of a numeric Jacobian at a design state: the
        order of the blocks' sparsity ``pattern`` (:func:`~suspopt.core.maths.structural_rows`,
        the same for every design of a model, so one compiled graph serves them) where its pivots
        are at least STRUCTURAL_FLOOR of their columns' largest there, else threshold partial
        pivoting at that state (:func:`~suspopt.core.maths.pivot_rows`)."""
        out = []
        for rows, cols in blocks[:2]:
            block = jacobian[np.ix_(rows, cols)]
            order = m.structural_rows(pattern[np.ix_(rows, cols)])
            out.append(order if m.pivot_quality(block, order) >= STRUCTURAL_FLOOR else m.pivot_rows(block))
        return tuple(out)
