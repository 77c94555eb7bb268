"""The one wall around CasADi.

Model code builds its expressions from the names here, so that it reads as plain vector maths
and works on CasADi symbols (SX/MX) and on plain numbers alike. Nothing outside this module
imports casadi.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

SX = ca.SX
MX = ca.MX
DM = ca.DM
Function = ca.Function

sin, cos, tan = ca.sin, ca.cos, ca.tan
asin, atan, atan2 = ca.asin, ca.atan, ca.atan2
sqrt, exp, fabs, sign = ca.sqrt, ca.exp, ca.fabs, ca.sign
fmax, fmin, if_else = ca.fmax, ca.fmin, ca.if_else
dot, cross = ca.dot, ca.cross
vertcat, horzcat, vec, reshape, vertsplit = ca.vertcat, ca.horzcat, ca.vec, ca.reshape, ca.vertsplit
jacobian, solve, substitute = ca.jacobian, ca.solve, ca.substitute
mmax, mmin, norm_inf, densify = ca.mmax, ca.mmin, ca.norm_inf, ca.densify
cse = ca.cse  # merge equal subexpressions: fewer operations, the same values to the last bit


def sym(name: str, n: int = 1):
    """A column of ``n`` SX symbols."""
    return ca.SX.sym(name, n)


def msym(name: str, n: int = 1, m: int = 1):
    """An MX symbol of shape (n, m)."""
    return ca.MX.sym(name, n, m)


def norm(v):
    return ca.sqrt(ca.dot(v, v))


def unit(v):
    return v / norm(v)


class Layout:
    """Names of the rows of a stacked column, so that outputs are read by name, not position.

    A graph output that must stay one column (to be mapped over many configurations in one
    call) is built with :meth:`stack` from a dict and read back with :meth:`index` or
    :meth:`unpack`; reordering ``names`` then changes nothing downstream.
    """

    def __init__(self, *names: str):
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate names in layout {names}")
        self.names = tuple(names)
        self._index = {n: i for i, n in enumerate(names)}

    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self):
        return iter(self.names)

    def index(self, name: str) -> int:
        return self._index[name]

    def stack(self, values: dict):
        """The values as one column, in layout order (every name must be given)."""
        return ca.vertcat(*[values[n] for n in self.names])

    def unpack(self, column) -> dict:
        """A stacked column (symbolic or a 1-D array) as a dict name -> entry."""
        return {n: column[i] for n, i in self._index.items()}


PIVOT_THRESHOLD = 0.1  # threshold pivoting: a row keeps its place unless below this share of the largest


def pivot_rows(a) -> tuple:
    """The row order of Gaussian elimination with threshold partial pivoting on the numeric square
    matrix ``a``: the rows of the pivots, in turn (for :func:`lu_solve`). A row stays the pivot of
    its own column while it is at least PIVOT_THRESHOLD of that column's largest candidate (as
    sparse LU codes pivot), so that the order does not change with every small change of ``a``:
    the growth of the elimination stays below (1 + 1/PIVOT_THRESHOLD) per column."""
    a = np.array(a, dtype=float)
    order = list(range(len(a)))
    for k in range(len(a)):
        column = np.abs(a[k:, k])
        i = k if column[0] >= PIVOT_THRESHOLD * column.max() else k + int(np.argmax(column))
        a[[k, i]], order[k], order[i] = a[[i, k]], order[i], order[k]
        if a[k, k] != 0.0:
            a[k + 1 :, k:] -= np.outer(a[k + 1 :, k] / a[k, k], a[k, k:])
    return tuple(order)


def structural_rows(pattern) -> tuple:
    """A row order for Gaussian elimination from a square sparsity ``pattern`` alone (True where
    an entry may be nonzero): in each column the first remaining row that may be nonzero there,
    its fill-in followed. It depends on no value, so matrices of one pattern share it."""
    pattern = np.array(pattern, dtype=bool)
    rows, order = list(range(len(pattern))), []
    for k in range(len(pattern)):
        candidates = [r for r in rows if pattern[r, k]]
        if not candidates:
            raise ValueError(f"column {k} of the pattern is structurally zero")
        r = candidates[0]
        order.append(r)
        rows.remove(r)
        for other in rows:
            if pattern[other, k]:
                pattern[other] |= pattern[r]
    return tuple(order)


def pivot_quality(a, rows) -> float:
    """The smallest ratio of a pivot to the largest candidate of its column when Gaussian
    elimination takes the rows of the numeric square matrix ``a`` in the order ``rows``
    (1 for partial pivoting; the growth of the elimination is at most 1 + 1/ratio per column)."""
    a = np.array(a, dtype=float)[list(rows)]
    worst = 1.0
    for k in range(len(a)):
        column = np.abs(a[k:, k])
        worst = min(worst, column[0] / column.max() if column.max() > 0 else 0.0)
        if a[k, k] != 0.0:
            a[k + 1 :, k:] -= np.outer(a[k + 1 :, k] / a[k, k], a[k, k:])
    return worst


def lu_solve(a, b, rows, pivots: bool = False):
    """a^-1 b for a small square SX matrix ``a``: Gaussian elimination on the rows of ``a`` taken in
    the order ``rows`` (a numeric pivot order, :func:`pivot_rows` at a nearby value of ``a``), its
    structural zeros skipped. CasADi's symbolic solve of such a matrix is a QR, whose expression (and
    its derivatives) is several times longer; with pivots chosen where ``a`` is well conditioned
    the elimination is as accurate. With ``pivots`` also the column of the pivots (U's diagonal)."""
    n = a.shape[0]
    u = [[a[r, j] for j in range(n)] for r in rows]
    x = [[b[r, j] for j in range(b.shape[1])] for r in rows]
    for k in range(n):
        for i in range(k + 1, n):
            if u[i][k].is_zero():
                continue
            f = u[i][k] / u[k][k]
            for j in range(k + 1, n):
                if not u[k][j].is_zero():
                    u[i][j] = u[i][j] - f * u[k][j]
            x[i] = [xi - f * xk for xi, xk in zip(x[i], x[k], strict=True)]
    for i in reversed(range(n)):
        for j in range(i + 1, n):
            if not u[i][j].is_zero():
                x[i] = [xi - u[i][j] * xj for xi, xj in zip(x[i], x[j], strict=True)]
        x[i] = [xi / u[i][i] for xi in x[i]]
    solution = ca.vertcat(*[ca.horzcat(*row) for row in x])
    return (solution, ca.vertcat(*[u[i][i] for i in range(n)])) if pivots else solution


def pivoted_solve(a, b):
    """a^-1 b for a small dense square SX matrix ``a`` by Gaussian elimination with partial
    pivoting, the row exchanges selections (``if_else``) in the expression: as LAPACK's getrf would
    pivot at every value of ``a``, for a matrix whose pivot order cannot be fixed beforehand."""
    n, k = a.shape[0], b.shape[1]
    rows = [[a[i, j] for j in range(n)] + [b[i, j] for j in range(k)] for i in range(n)]
    for c in range(n):
        for i in range(c + 1, n):  # row c ends up with the largest |entry| of column c
            swap = ca.fabs(rows[i][c]) > ca.fabs(rows[c][c])
            pairs = list(zip(rows[i], rows[c], strict=True))
            rows[c] = [ca.if_else(swap, x, y) for x, y in pairs]
            rows[i] = [ca.if_else(swap, y, x) for x, y in pairs]
        for i in range(c + 1, n):
            f = rows[i][c] / rows[c][c]
            below = zip(rows[i][c + 1 :], rows[c][c + 1 :], strict=True)
            rows[i] = rows[i][: c + 1] + [x - f * y for x, y in below]
    x = [None] * n
    for i in reversed(range(n)):
        acc = rows[i][n:]
        for j in range(i + 1, n):
            acc = [v - rows[i][j] * xj for v, xj in zip(acc, x[j], strict=True)]
        x[i] = [v / rows[i][i] for v in acc]
    return ca.vertcat(*[ca.horzcat(*r) for r in x])


def to_numpy(x) -> np.ndarray:
    """A CasADi value (or number) as a float ndarray of its dense shape."""
    return np.array(ca.DM(x).full(), dtype=float)


def version() -> str:
    """The version of the CasADi this process runs."""
    return ca.__version__


def to_float(x) -> float:
    return float(ca.DM(x))


class _StopCallback(ca.Callback):
    """IPOPT's iteration callback: asks ``stop()`` at every iteration; True ends the solve with
    ``User_Requested_Stop`` (how a signal noted meanwhile stops a solve at once)."""

    def __init__(self, name: str, sizes: dict, stop):
        ca.Callback.__init__(self)
        self._sizes, self._stop = sizes, stop
        self.construct(name, {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        return [1 if self._stop() else 0]


class _StoppableSolver:
    """An IPOPT solver with its iteration callback, which must live as long as the solver."""

    def __init__(self, solver, callback):
        self._solver, self._callback = solver, callback

    def __call__(self, *args, **kwargs):
        return self._solver(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._solver, name)


def nlpsol(name: str, nlp: dict, opts: dict, stop=None):
    """IPOPT on an NLP dict {"x", "f", "g", "p"}; ``stop()``, if given, is asked at every
    iteration and ends the solve (status ``User_Requested_Stop``) when it returns True."""
    if stop is None:
        return ca.nlpsol(name, "ipopt", nlp, opts)
    nx, ng, np_ = (nlp[k].numel() if k in nlp else 0 for k in ("x", "g", "p"))
    sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "p": np_, "lam_p": np_, "f": 1}
    callback = _StopCallback(f"{name}_stop", sizes, stop)
    return _StoppableSolver(ca.nlpsol(name, "ipopt", nlp, {**opts, "iteration_callback": callback}), callback)


def rootfinder(name: str, residual, *, tol: float, max_iter: int):
    """Newton rootfinder that can be code-generated (CasADi ``fast_newton``).

    ``fast_newton`` returns whatever its last iterate was when it fails (or NaN); callers must
    check the residual of every solution themselves.
    """
    opts = {"abstol": tol, "max_iter": max_iter, "error_on_fail": False}
    return ca.rootfinder(name, "fast_newton", residual, opts)


CODEGEN_OPTIONS = {"with_header": False}
CODEGEN_FORMAT = 2  # raise it when the way a binary is made changes in a way the key cannot see


def compile_functions(functions, cache_dir, flags=("-O1",), flags_for=None):
    """Generate C for CasADi functions, compile each once into ``cache_dir``, load the binaries.

    The binary is named by a hash of everything that makes it: the function's serialisation
    (which describes it completely and costs a third of generating its code), CasADi's version,
    the code generator's options, the compiler, its flags and CODEGEN_FORMAT; so a changed model
    compiles anew and an unchanged one loads at once. The compilers run in parallel;
    ``flags_for`` maps a function name to its own flags. Returns the loaded functions, or
    ``None`` when no C compiler is available.
    """
    import hashlib
    import os
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        return None
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    jobs, paths = [], []
    for fn in functions:
        fl = tuple((flags_for or {}).get(fn.name(), flags))
        made_by = f"{CODEGEN_FORMAT} {ca.__version__} {CODEGEN_OPTIONS} {shutil.which(cc)} {fl}"
        key = hashlib.sha256(f"{made_by} {fn.serialize()}".encode()).hexdigest()[:20]
        lib = cache_dir / f"{fn.name()}_{key}.so"
        paths.append(lib)
        if lib.exists():
            continue
        gen = ca.CodeGenerator(f"{fn.name()}.c", CODEGEN_OPTIONS)
        gen.add(fn)
        code = gen.dump()
        tmp = Path(tempfile.mkdtemp(dir=cache_dir))
        (tmp / "f.c").write_text(code)
        cmd = [cc, *fl, "-fPIC", "-shared", "-o", str(tmp / "f.so"), str(tmp / "f.c"), "-lm"]
        jobs.append((subprocess.Popen(cmd, stderr=subprocess.PIPE), tmp, lib))
    for proc, tmp, lib in jobs:
        _, err = proc.communicate()
        if proc.returncode != 0:
            shutil.rmtree(tmp, ignore_errors=True)
            raise RuntimeError(f"compiling {lib.name} failed: {err.decode(errors='replace')[:500]}")
        os.replace(tmp / "f.so", lib)  # atomic: a half-written binary is never loaded
        shutil.rmtree(tmp, ignore_errors=True)
    return [ca.external(fn.name(), str(lib)) for fn, lib in zip(functions, paths, strict=True)]
