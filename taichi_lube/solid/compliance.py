"""Compliance (influence-coefficient) matrices of the skirt and the cylinder barrel (docs/model.md s. 6).

A compliance matrix ``C`` [m/N] lives on the film grid, flattened in C order over
``(theta, y)`` (``n = nt * ny``, node ``k = i * ny + j``). It maps the nodal normal forces
``F_j = p_j A_j`` [N] (``A_j`` the half-domain area weights of ``film.skirt.SkirtGrid``) to the gap
opening ``d_i = sum_j C_ij F_j`` [m], positive where the loaded surface moves away from the
film. The half domain carries the thrust-plane symmetry, so a column is the response to a
unit load at node ``j`` and at its mirror image.

Built in (``shell_compliance``): a 3-D linear-elastic finite-element model (scikit-fem,
quadratic tetrahedra) of a half cylindrical shell ``r_in <= r <= r_out``,
``0 <= theta <= pi``, ``y_lo <= y <= y_hi``, with symmetry (``u . e_y = 0``) on the thrust
plane. Its film surface is meshed on the film grid itself; the unit load at node ``j`` is a
pressure over the film-node hat function ``phi_j`` that carries 1 N in all, and ``C_ij`` is
the hat-weighted mean normal displacement under it, ``int phi_i (-u . n) dS / int phi_i dS``
(Galerkin sampling: ``C = diag(1/a) B^T K^-1 B diag(1/a)``, symmetric and positive definite
as Maxwell-Betti requires, where point sampling would be so only to discretisation error).
One sparse factorisation (CHOLMOD's supernodal Cholesky where scikit-sparse is installed,
else SuperLU), then the loads' back-substitutions in dense blocks. The skirt (``surface="outer"``) is joined to the crown at its top edge and carried by the
pin boss (a fixed circular patch at ``theta = 90 deg``); the barrel (``surface="inner"``) is
held at both ends.

Imported (``import_compliance``): a matrix on its own node coordinates (``theta`` [rad],
``y`` [m] from the skirt top), mapped onto the film grid by linear interpolation ``P``:
``C_film = P C P^T`` (displacements interpolated, loads distributed by the transpose, as
virtual work requires).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict, dataclass

import numpy as np

CACHE_VERSION = 3
ASSEMBLY_CHUNK = 20000     # tetrahedra per assembly pass (memory, not accuracy)


@dataclass(frozen=True)
class Shell:
    """A half cylindrical shell of the FE model (lengths [m], modulus [Pa])."""

    r_in: float
    r_out: float
    y_lo: float                 # axial extent; the film grid spans 0..L inside it
    y_hi: float
    modulus: float
    poisson: float
    surface: str                # "outer" (skirt: film outside) or "inner" (barrel: film inside)
    clamp_lo: bool = False      # fixed at y = y_lo (skirt: joined to the crown)
    clamp_hi: bool = False      # fixed at y = y_hi
    boss_y: float = float("nan")    # pin-boss centre [m], at theta = 90 deg; nan: none
    boss_radius: float = 0.0
    layers: int = 1             # quadratic elements through the wall
    full: bool = False          # the whole shell (0 <= theta < 2 pi, both pin bosses), no symmetry plane

    def __post_init__(self):
        if not 0.0 < self.r_in < self.r_out:
            raise ValueError(f"Shell: expected 0 < r_in < r_out, got r_in={self.r_in!r}, r_out={self.r_out!r} m")
        if self.surface not in ("outer", "inner"):
            raise ValueError(f"Shell.surface={self.surface!r}: expected 'outer' or 'inner'")
        if not (self.modulus > 0 and 0.0 <= self.poisson < 0.5):
            raise ValueError(f"Shell: modulus={self.modulus!r} Pa must be > 0 and poisson={self.poisson!r} in [0, 0.5)")
        if not (isinstance(self.layers, int) and self.layers >= 1):
            raise ValueError(f"Shell.layers={self.layers!r}: expected a whole number >= 1")

    @property
    def r_film(self) -> float:
        return self.r_out if self.surface == "outer" else self.r_in


# --------------------------------------------------------------------------- the FE model

def _axial_nodes(y, y_lo, y_hi):
    """Film nodes y plus extension nodes out to [y_lo, y_hi] at about the film's spacing next to
    each end (a graded axis's differs at the two)."""
    parts = [y]
    for length, sign, dy in ((y[0] - y_lo, -1.0, y[1] - y[0]), (y_hi - y[-1], 1.0, y[-1] - y[-2])):
        if length > 1e-12:
            n = max(1, int(np.ceil(length / dy - 1e-9)))
            ext = np.linspace(0.0, length, n + 1)[1:]
            parts.append(y[0] - ext if sign < 0 else y[-1] + ext)
    return np.unique(np.concatenate(parts))


def fe_mesh(shell: Shell, theta, y):
    """The tetrahedral mesh of the half shell: the film grid's theta nodes and axial nodes. The
    full shell (``shell.full``, ``theta`` the full domain's nodes, 0 to pi and their mirror
    images) is the half shell's mesh and its mirror image about the thrust plane, joined there:
    a mesh symmetric to the element, so that a symmetric load gives the half model's answer."""
    from skfem import MeshTet

    theta = np.asarray(theta, float)
    if shell.full:
        theta = theta[theta <= np.pi + 1e-12]
    zs = _axial_nodes(np.asarray(y, float), shell.y_lo, shell.y_hi)
    m = MeshTet.init_tensor(np.linspace(shell.r_in, shell.r_out, shell.layers + 1), theta, zs)
    r, q, z = m.p
    p = np.vstack([r * np.cos(q), r * np.sin(q), z])
    if not shell.full:
        return MeshTet(p, m.t)
    # mirror y -> -y; the vertices on the plane (theta = 0 and pi) are shared
    on = np.abs(q) < 1e-12
    on |= np.abs(q - np.pi) < 1e-12
    index = np.arange(p.shape[1])
    index[~on] = p.shape[1] + np.arange(int((~on).sum()))
    pm = p[:, ~on] * np.array([[1.0], [-1.0], [1.0]])
    tm = index[m.t][[1, 0, 2, 3]]          # two vertices swapped: the mirror keeps the orientation
    return MeshTet(np.hstack([p, pm]), np.hstack([m.t, tm]))


class ShellModel:
    """The assembled FE problem: stiffness, film-surface load operator and supports.

    ``film_vertex[k]`` is the mesh vertex of film node ``k``; ``load`` is the sparse matrix
    ``B[a, k] = int hat_k (v_a . n) dS`` over the film surface (``n`` the body's outward normal),
    so a film pressure ``p`` (nodal values) loads the body with ``-B p``.
    """

    def __init__(self, shell: Shell, theta, y):
        from skfem import Basis, BilinearForm, ElementTetP1, ElementTetP2, ElementVector, FacetBasis, LinearForm, asm
        from skfem.helpers import dot
        from skfem.models.elasticity import lame_parameters, linear_elasticity
        from scipy.spatial import cKDTree

        self.shell = shell
        theta = np.asarray(theta, float)
        y = np.asarray(y, float)
        self.mesh = m = fe_mesh(shell, theta, y)
        self.basis = ib = Basis(m, ElementVector(ElementTetP2()), intorder=2)
        # assembled in element chunks: one pass holds a dense (30 x 30 x elements) array of
        # local matrices, which alone took 10 GB at 145x81; chunks sum to the same matrix
        form = linear_elasticity(*lame_parameters(shell.modulus, shell.poisson))
        K = None
        for chunk in np.array_split(np.arange(m.nelements), max(1, m.nelements // ASSEMBLY_CHUNK)):
            Kc = asm(form, Basis(m, ib.elem, intorder=2, elements=chunk, dofs=ib.dofs))
            K = Kc if K is None else K + Kc
        self.K = K.tocsr()
        rf = shell.r_film
        # film-surface facets: boundary facets whose vertices all lie on the film radius and
        # within the film's axial extent (a facet's midpoint sits inside the radius)
        bf = m.boundary_facets()
        xv = m.p[:, m.facets[:, bf]]                       # (3, 3 vertices, n facets)
        on = np.all(np.abs(np.hypot(xv[0], xv[1]) - rf) < 1e-9 * rf, axis=0)
        on &= np.all((xv[2] > y[0] - 1e-12) & (xv[2] < y[-1] + 1e-12), axis=0)
        fac = bf[on]
        fu = FacetBasis(m, ib.elem, facets=fac, intorder=4)
        fp = FacetBasis(m, ElementTetP1(), facets=fac, quadrature=(fu.X, fu.W))

        @BilinearForm
        def load(u, v, w):
            return u * dot(v, w.n)

        @LinearForm
        def one(v, w):
            return v

        TH, Y = np.meshgrid(theta, y, indexing="ij")
        pts = np.column_stack([rf * np.cos(TH.ravel()), rf * np.sin(TH.ravel()), Y.ravel()])
        dist, vid = cKDTree(m.p.T).query(pts)
        if dist.max() > 1e-9 * rf:
            raise RuntimeError("FE mesh: a film node has no vertex (internal error)")
        self.film_vertex = vid
        self.load = asm(load, fp, fu).tocsc()[:, vid]
        self.hat_area = asm(one, fp)[vid]                     # [m^2], the 1 N scaling
        sgn = 1.0 if shell.surface == "outer" else -1.0
        self.normal = sgn * np.column_stack([np.cos(TH.ravel()), np.sin(TH.ravel())])
        self.fixed = self._supports(theta)

    def _supports(self, theta):
        m, ib, s = self.mesh, self.basis, self.shell
        tol = 1e-9 * s.r_out
        dofs = [] if s.full else [ib.get_dofs(facets=m.facets_satisfying(lambda x: np.abs(x[1]) < tol)).all(["u^2"])]
        for flag, z0 in ((s.clamp_lo, s.y_lo), (s.clamp_hi, s.y_hi)):
            if flag:
                dofs.append(ib.get_dofs(facets=m.facets_satisfying(lambda x, z0=z0: np.abs(x[2] - z0) < tol)).all())
        if np.isfinite(s.boss_y) and s.boss_radius > 0:
            rm = 0.5 * (s.r_in + s.r_out)

            def boss(x):                   # at theta = 90 deg (and at 270 deg on the full shell)
                q = np.abs(np.arctan2(x[1], x[0])) if s.full else np.arctan2(x[1], x[0])
                return (rm * (q - np.pi / 2)) ** 2 + (x[2] - s.boss_y) ** 2 < s.boss_radius ** 2

            b = ib.get_dofs(facets=m.facets_satisfying(boss)).all()
            if b.size == 0:
                raise ValueError(f"pin boss of radius {s.boss_radius:g} m at y = {s.boss_y:g} m covers no FE node; "
                                 "raise compliance.boss_radius or refine the grid")
            dofs.append(b)
        return np.unique(np.concatenate(dofs))

    def factorise(self, solver="auto"):
        """``(free, solve)``: the free DOFs and ``solve(rhs)`` for ``K_ff x = rhs`` (one or many
        right-hand sides as columns), from one sparse factorisation of the constrained stiffness.

        ``solver``: "cholmod" (CHOLMOD's supernodal Cholesky through scikit-sparse, the ``fe``
        extra: its multi-right-hand-side solves run as dense blocks through BLAS-3), "superlu"
        (scipy's SuperLU, always available) or "auto" (CHOLMOD where it is installed).
        """
        import scipy.sparse.linalg as spl

        free = np.setdiff1d(np.arange(self.basis.N), self.fixed)
        Kff = self.K[free][:, free].tocsc()
        if solver not in ("auto", "cholmod", "superlu"):
            raise ValueError(f"solver={solver!r}: expected 'auto', 'cholmod' or 'superlu'")
        if solver != "superlu":
            try:
                from sksparse.cholmod import cholesky
            except ImportError:
                if solver == "cholmod":
                    raise ImportError("solver='cholmod' needs scikit-sparse: pip install 'taichi-lube[fe]' "
                                      "(with SuiteSparse's headers, Debian's libsuitesparse-dev)") from None
            else:
                return free, cholesky(Kff)
        # K is symmetric: a minimum-degree ordering of K + K^T in symmetric mode fills the
        # factor 40% less than COLAMD's, and its back-substitutions as much faster
        return free, spl.splu(Kff, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True)).solve

    def normal_displacement(self, u):
        """Outward normal displacement u . n at the film nodes for FE displacement(s) ``u``."""
        nd = self.basis.nodal_dofs[:, self.film_vertex]
        return (u[nd[0]] * self.normal[:, :1] + u[nd[1]] * self.normal[:, 1:]) if u.ndim == 2 else (
            u[nd[0]] * self.normal[:, 0] + u[nd[1]] * self.normal[:, 1])

    def mean_normal_displacement(self, u):
        """Hat-weighted mean of u . n at the film nodes: (B^T u)/a, the opening the film sees."""
        return (self.load.T @ u) / (self.hat_area[:, None] if u.ndim == 2 else self.hat_area)

    def solve_pressure(self, p):
        """FE displacement for a film pressure field ``p`` [Pa] (nodal, flattened)."""
        free, solve = self.factorise()
        u = np.zeros(self.basis.N)
        u[free] = solve(-(self.load @ np.asarray(p, float))[free])
        return u


def shell_compliance(shell: Shell, theta, y, loaded=None, progress=None, block=128, solver="auto"):
    """Compliance matrix [m/N] of ``shell`` on the film grid (see the module docstring).

    ``loaded``: boolean mask (nt, ny) of the nodes that can carry a load (the film nodes; the
    pin-boss relief carries none); other columns are zero. ``progress``: a callable
    ``(done, total)`` or None. ``block``: loads solved together (a dense block of right-hand
    sides); ``solver``: see ``ShellModel.factorise`` (the matrices agree to round-off).
    """
    model = ShellModel(shell, theta, y)
    free, solve = model.factorise(solver)
    n = model.film_vertex.size
    cols = np.flatnonzero(np.ones(n, bool) if loaded is None else np.asarray(loaded, bool).ravel())
    Bf = model.load[free].tocsc()                          # the film-surface loads on the free DOFs
    BfT = Bf.T.tocsr()
    C = np.zeros((n, n))
    for k0 in range(0, cols.size, block):
        ks = cols[k0:k0 + block]
        u = solve(-Bf[:, ks].toarray())                    # free DOFs under unit pressure hats
        # C = -(B^T u)/a_i/a_k: the hat-weighted mean opening per newton of load
        C[:, ks] = -(BfT @ u) / model.hat_area[:, None] / model.hat_area[ks]
        if progress is not None:
            progress(min(k0 + block, cols.size), cols.size)
    return C


# --------------------------------------------------------------------------- the cache

def cache_dir() -> str:
    """``compliance/`` under the project's cache folder (``runtime.cache_root``)."""
    from ..runtime import cache_root

    return os.path.join(cache_root(), "compliance")


def _key(shell, theta, y, loaded):
    import skfem

    payload = dict(v=CACHE_VERSION, skfem=skfem.__version__, shell=asdict(shell),
                   theta=np.round(np.asarray(theta, float), 15).tolist(), y=np.round(np.asarray(y, float), 15).tolist(),
                   loaded=None if loaded is None else np.flatnonzero(np.asarray(loaded).ravel()).tolist())
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=repr).encode()).hexdigest()[:24]


def cached_file(shell: Shell, theta, y, loaded=None, folder=None):
    """The cache file that serves ``cached_shell_compliance`` with these arguments without a
    build: its own, or the same model's all-nodes matrix where ``loaded`` is given; None where
    neither exists (the call would build)."""
    folder = folder or cache_dir()
    own = os.path.join(folder, f"{shell.surface}-{_key(shell, theta, y, loaded)}.npz")
    if os.path.exists(own):
        return own
    if loaded is not None:
        full = os.path.join(folder, f"{shell.surface}-{_key(shell, theta, y, None)}.npz")
        if os.path.exists(full):
            return full
    return None


def cached_shell_compliance(shell: Shell, theta, y, loaded=None, progress=None, folder=None):
    """``shell_compliance`` through an on-disk cache keyed by everything it depends on.

    Returns ``(C, path, was_cached)``. A ``loaded`` mask is also served from the model's
    all-nodes matrix where only that is cached. The file is written to a temporary name and
    renamed, so an interrupted build never leaves a half-written matrix.
    """
    folder = folder or cache_dir()
    path = os.path.join(folder, f"{shell.surface}-{_key(shell, theta, y, loaded)}.npz")
    found = cached_file(shell, theta, y, loaded, folder)
    if found is not None:
        with np.load(found) as f:
            C = f["C"]
        if found != path:
            # the same FE model with every node loaded (built as the FE grid of a finer film
            # grid) holds these columns too: the same back-substitutions, the others zeroed
            C[:, ~np.asarray(loaded, bool).ravel()] = 0.0
        return C, found, True
    C = shell_compliance(shell, theta, y, loaded=loaded, progress=progress)
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz.tmp")
    os.close(fd)
    try:
        with open(tmp, "wb") as f:
            np.savez(f, C=C)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return C, path, False


# --------------------------------------------------------------------------- imported matrices

FORMATS = (".npz", ".mtx", ".csv")


MAX_IMPORT_ROWS = 20000
"""The most rows an imported compliance may have: 3.2 GB dense in float64 (the 145x81 film grid
has 11,745 nodes)."""


def _declared_shape(path, ext):
    """The matrix shape a file declares, read from its header without loading it (a 12 MB .npz
    can hold a 40000^2 matrix of zeros); None where it cannot be told (then the load decides)."""
    import zipfile

    import scipy.io

    if ext == ".mtx":
        return tuple(scipy.io.mminfo(path)[:2])
    if ext == ".npz":
        with zipfile.ZipFile(path) as z:
            if "C.npy" not in z.namelist():
                return None
            with z.open("C.npy") as f:
                version = np.lib.format.read_magic(f)
                read = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
                return read[version](f)[0] if version in read else None
    return None


def read_matrix(path, nodes=None, key="compliance"):
    """Read an exported compliance matrix: ``(C [m/N], theta [rad], y [m])``.

    ``.npz``: arrays ``C`` (n, n), ``theta`` (n,), ``y`` (n,). ``.mtx`` (Matrix Market) and
    ``.csv`` (n rows of n numbers): the matrix only; ``nodes`` is then a CSV with a header
    ``theta_rad, y_m`` and one row per matrix row.
    """
    import scipy.io

    ext = os.path.splitext(str(path))[1].lower()
    if ext not in FORMATS:
        raise ValueError(f"{key}={str(path)!r}: expected a {', '.join(FORMATS)} file")
    import zipfile

    from ..csvfile import input_file

    input_file(path, f"{key}={str(path)!r}", 8 * MAX_IMPORT_ROWS ** 2 * 3)
    try:
        shape = _declared_shape(path, ext)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError):
        shape = None                    # a damaged header: the load below says what is wrong
    if shape is not None and max(shape) > MAX_IMPORT_ROWS:
        raise ValueError(f"{key}={str(path)!r}: declares a {' x '.join(str(n) for n in shape)} matrix, over the "
                         f"{MAX_IMPORT_ROWS} rows an imported compliance may have; export it on the film grid")
    if ext == ".npz":
        try:
            f = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError(f"{key}={str(path)!r}: not a readable .npz of numeric arrays ({exc}); expected "
                             "C, theta, y saved with numpy.savez") from None
        if not hasattr(f, "files"):
            raise ValueError(f"{key}={str(path)!r}: a single array, not an .npz archive; expected C, theta, y "
                             "saved with numpy.savez")
        with f:
            missing = [k for k in ("C", "theta", "y") if k not in f]
            if missing:
                raise ValueError(f"{key}={str(path)!r}: the .npz lacks {', '.join(missing)} (needs C, theta, y)")
            try:
                C, theta, y = f["C"], f["theta"], f["y"]
            except ValueError:
                # object arrays need pickle, which can run code from the file: never loaded
                raise ValueError(f"{key}={str(path)!r}: holds Python objects (pickled data), which are never "
                                 "loaded; save C, theta, y as numeric arrays") from None
    else:
        if nodes is None:
            raise ValueError(f"{key}={str(path)!r}: a {ext} matrix carries no node coordinates; give "
                             f"{key}_nodes, a CSV with columns theta_rad, y_m")
        if ext == ".mtx":
            try:
                C = scipy.io.mmread(path)
            except (ValueError, OSError, UnicodeDecodeError) as exc:
                raise ValueError(f"{key}={str(path)!r}: not a Matrix Market file ({exc})") from None
            C = C.toarray() if hasattr(C, "toarray") else np.asarray(C)
        else:
            try:
                C = np.loadtxt(path, delimiter=",", ndmin=2)
            except ValueError as exc:
                raise ValueError(f"{key}={str(path)!r}: not a numeric CSV matrix ({exc})") from None
        theta, y = read_nodes(nodes, key=f"{key}_nodes")
    if any(np.iscomplexobj(a) for a in (C, theta, y)):
        raise ValueError(f"{key}={str(path)!r}: complex entries; a compliance is real (its imaginary part would be "
                         "dropped)")
    try:
        C = np.asarray(C, float)
        theta, y = np.asarray(theta, float).ravel(), np.asarray(y, float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"{key}={str(path)!r}: C, theta and y must be numeric arrays (found text or objects)") from None
    if C.ndim != 2 or C.shape[0] != C.shape[1]:
        raise ValueError(f"{key}={str(path)!r}: expected a square matrix, got shape {C.shape}")
    if not (theta.size == y.size == C.shape[0]):
        raise ValueError(f"{key}={str(path)!r}: {C.shape[0]} matrix rows but {theta.size} theta and {y.size} y "
                         "coordinates; one node per row is needed")
    if not (np.isfinite(C).all() and np.isfinite(theta).all() and np.isfinite(y).all()):
        raise ValueError(f"{key}={str(path)!r}: NaN or infinite entries")
    check_compliance(C, f"{key}={str(path)!r}")
    return C, theta, y


SYMMETRY_TOL = 1e-6
"""Largest max |C - C^T| / max |C| of an imported compliance: Maxwell-Betti reciprocity makes a
compliance symmetric; an export in single precision differs by about 1e-7."""


def check_compliance(C, what="compliance"):
    """Refuse a matrix that cannot be a compliance: on the nodes that take a load (its non-zero
    columns; a column of zeros is a node that carries none, such as the pin-boss relief, whose
    row still moves), not symmetric (to ``SYMMETRY_TOL``) or not positive definite (the work of
    the loads on their own displacements must be positive)."""
    scale = float(np.abs(C).max())
    if scale == 0.0:
        raise ValueError(f"{what}: all zero; a compliance matrix must be positive definite")
    loaded = np.flatnonzero(np.any(C != 0.0, axis=0))
    C = C[np.ix_(loaded, loaded)]
    asym = float(np.abs(C - C.T).max()) / scale
    if asym > SYMMETRY_TOL:
        i, j = loaded[list(np.unravel_index(int(np.argmax(np.abs(C - C.T))), C.shape))]
        raise ValueError(f"{what}: not symmetric (max |C - C^T|/max |C| = {asym:.3g} > {SYMMETRY_TOL:g}, at "
                         f"row {i}, column {j}); a compliance is symmetric by reciprocity")
    S = 0.5 * (C + C.T)
    try:
        np.linalg.cholesky(S)       # succeeds exactly when S is positive definite
        return
    except np.linalg.LinAlgError:
        pass
    w = np.linalg.eigvalsh(S)
    if w[-1] <= 0.0:
        raise ValueError(f"{what}: negative definite (largest eigenvalue {w[-1]:.3g} m/N); a compliance is "
                         "positive definite: check the sign convention (positive opens the gap)")
    if w[0] <= 0.0:
        raise ValueError(f"{what}: indefinite (eigenvalues from {w[0]:.3g} to {w[-1]:.3g} m/N); a compliance "
                         "is positive definite")


def read_nodes(path, key="compliance_nodes"):
    from ..csvfile import MAX_TABLE_BYTES, input_file

    input_file(path, f"{key}={str(path)!r}", MAX_TABLE_BYTES)
    try:
        with open(path, encoding="utf-8") as f:
            header = [h.strip().lower() for h in f.readline().split(",")]
    except UnicodeDecodeError:
        raise ValueError(f"{key}={str(path)!r}: not UTF-8 text (a binary file?); expected a CSV 'theta_rad, y_m'") from None
    if header[:2] != ["theta_rad", "y_m"]:
        raise ValueError(f"{key}={str(path)!r}: its header does not start with the columns 'theta_rad, y_m'")
    try:
        a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{key}={str(path)!r}: not numeric ({exc})") from None
    return a[:, 0], a[:, 1]


def write_matrix(path, C, theta, y, nodes=None):
    """Write ``C`` in the format of ``path``'s extension (and its node CSV for .mtx/.csv)."""
    import scipy.io

    ext = os.path.splitext(str(path))[1].lower()
    if ext == ".npz":
        np.savez(path, C=C, theta=theta, y=y)
        return
    if ext == ".mtx":
        scipy.io.mmwrite(path, np.asarray(C))
    elif ext == ".csv":
        np.savetxt(path, C, delimiter=",", fmt="%.17g")
    else:
        raise ValueError(f"path={str(path)!r}: expected a {', '.join(FORMATS)} file")
    if nodes is None:
        raise ValueError("nodes: a .mtx or .csv matrix needs a nodes CSV path")
    np.savetxt(nodes, np.column_stack([theta, y]), delimiter=",", header="theta_rad,y_m", comments="", fmt="%.17g")


def interpolation_matrix(src_theta, src_y, dst_theta, dst_y, R, L, key="compliance"):
    """Sparse ``P`` (n_dst, n_src) of linear interpolation from scattered source nodes.

    Barycentric weights on a Delaunay triangulation of ``(R theta, y)``: exact for fields
    linear in theta and y. Source nodes outside the skirt (theta outside [0, pi], y outside
    [0, L]) and film nodes outside the source nodes' hull are errors.
    """
    import scipy.sparse as sp
    from scipy.spatial import Delaunay

    tol = 1e-9
    out = (src_theta < -tol) | (src_theta > np.pi + tol) | (src_y < -tol * L) | (src_y > L * (1 + tol))
    if out.any():
        k = int(np.argmax(out))
        raise ValueError(f"{key}: node {k} at theta = {np.degrees(src_theta[k]):.3f} deg, y = {src_y[k] * 1e3:.3f} mm "
                         f"lies outside the skirt (theta in [0, 180] deg, y in [0, {L * 1e3:g}] mm)")
    src = np.column_stack([R * src_theta, src_y])
    dst = np.column_stack([R * np.asarray(dst_theta).ravel(), np.asarray(dst_y).ravel()])
    from scipy.spatial import QhullError

    try:
        tri = Delaunay(src)
    except QhullError:
        raise ValueError(f"{key}: the matrix's {src.shape[0]} nodes span no area of the skirt (collinear or "
                         "repeated); the nodes must cover the skirt in theta and y") from None
    s = tri.find_simplex(dst, tol=1e-12)
    if np.any(s < 0):
        k = int(np.argmax(s < 0))
        raise ValueError(f"{key}: film node at theta = {np.degrees(dst[k, 0] / R):.3f} deg, y = {dst[k, 1] * 1e3:.3f} mm "
                         "is outside the matrix's nodes; the matrix must cover the whole skirt")
    T = tri.transform[s]
    bary = np.einsum("nij,nj->ni", T[:, :2], dst - T[:, 2])
    w = np.column_stack([bary, 1.0 - bary.sum(axis=1)])
    rows = np.repeat(np.arange(dst.shape[0]), 3)
    return sp.csr_matrix((w.ravel(), (rows, tri.simplices[s].ravel())), shape=(dst.shape[0], src.shape[0]))


def import_compliance(path, theta, y, R, L, nodes=None, key="compliance"):
    """An exported matrix mapped onto the film grid ``theta x y``: ``P C P^T`` [m/N]."""
    C, th, yy = read_matrix(path, nodes=nodes, key=key)
    TH, Y = np.meshgrid(theta, y, indexing="ij")
    P = interpolation_matrix(th, yy, TH.ravel(), Y.ravel(), R, L, key=key)
    return np.asarray(P @ (P @ C).T).T
