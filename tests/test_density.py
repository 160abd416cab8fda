"""SPH density, smoothing lengths, interpolation and gradients (``sphkit.density`` & co.).

- Every estimate equals an O(N^2) numpy twin on seeded random sets, open and periodic: the twin
  has its own kernel formulas (checked here by quadrature), its own minimum image (written as
  the core writes it, ``dx -> dx -+ L`` past ``+-L/2``) and its own kNN rule. Tolerance 1e-12
  relative; the measured error is printed.
- Physics: periodic lattices get their true density within the per-kernel tolerances of
  ``LATTICE_TOL``; a Plummer sphere of 1e5 particles gets its analytic profile (see
  ``test_plummer_sphere`` for why the self-contribution matters there); the difference form is
  exact for constants, the corrected form for linear fields; the h-rho iteration is
  self-consistent and its Omega is drho/dh.
- Thread parity, bad input (ValueError naming the argument), non-convergence, input forms.

Run with ``pytest -s tests/test_density.py`` to see the printed errors.
"""

import functools
import math
import warnings

import numpy as np
import pytest
from scipy import integrate, special

import sphkit

KERNELS = sphkit.kernel_names()
SMOOTH_KERNELS = [k for k in KERNELS if k != "top_hat"]  # those with a gradient
DIMS = (1, 2, 3)
TWIN_RTOL = 1e-12


# --------------------------------------------------------------------------------------------
# the twin's kernels: W(r, h) = sigma_d h^-d f(q), q = r / h, h the support radius


def _pos(x, n):
    return np.where(x > 0.0, x, 0.0) ** n


def _gaussian_sigma(dim):
    # truncated at q = 3 and renormalised by the retained fraction of exp(-q^2)
    retained = {
        1: special.erf(3.0),
        2: 1.0 - math.exp(-9.0),
        3: special.erf(3.0) - 6.0 / math.sqrt(math.pi) * math.exp(-9.0),
    }[dim]
    return math.pi ** (-dim / 2) / retained


#: name -> (support, sigma(dim), f(q, dim), df/dq(q, dim)); formulas from the README table.
TWIN_KERNELS = {
    "cubic_spline": (
        1.0,
        lambda d: {1: 4 / 3, 2: 40 / (7 * math.pi), 3: 8 / math.pi}[d],
        lambda q, d: np.where(q < 0.5, 1 - 6 * q**2 + 6 * q**3, 2 * _pos(1 - q, 3)),
        lambda q, d: np.where(q < 0.5, -12 * q + 18 * q**2, -6 * _pos(1 - q, 2)),
    ),
    "gaussian": (
        3.0,
        _gaussian_sigma,
        lambda q, d: np.where(q < 3, np.exp(-(q**2)), 0.0),
        lambda q, d: np.where(q < 3, -2 * q * np.exp(-(q**2)), 0.0),
    ),
    "top_hat": (
        1.0,
        lambda d: {1: 0.5, 2: 1 / math.pi, 3: 3 / (4 * math.pi)}[d],
        lambda q, d: np.where(q < 1, 1.0, 0.0),
        lambda q, d: np.zeros_like(q),
    ),
    "wendland_c2": (
        1.0,
        lambda d: {1: 5 / 4, 2: 7 / math.pi, 3: 21 / (2 * math.pi)}[d],
        lambda q, d: _pos(1 - q, 3) * (1 + 3 * q) if d == 1 else _pos(1 - q, 4) * (1 + 4 * q),
        lambda q, d: -12 * q * _pos(1 - q, 2) if d == 1 else -20 * q * _pos(1 - q, 3),
    ),
    "wendland_c4": (
        1.0,
        lambda d: {1: 3 / 2, 2: 9 / math.pi, 3: 495 / (32 * math.pi)}[d],
        lambda q, d: (
            _pos(1 - q, 5) * (1 + 5 * q + 8 * q**2)
            if d == 1
            else _pos(1 - q, 6) * (1 + 6 * q + 35 / 3 * q**2)
        ),
        lambda q, d: (
            -14 * q * _pos(1 - q, 4) * (1 + 4 * q)
            if d == 1
            else -56 / 3 * q * _pos(1 - q, 5) * (1 + 5 * q)
        ),
    ),
    "wendland_c6": (
        1.0,
        lambda d: {1: 55 / 32, 2: 78 / (7 * math.pi), 3: 1365 / (64 * math.pi)}[d],
        lambda q, d: (
            _pos(1 - q, 7) * (1 + 7 * q + 19 * q**2 + 21 * q**3)
            if d == 1
            else _pos(1 - q, 8) * (1 + 8 * q + 25 * q**2 + 32 * q**3)
        ),
        lambda q, d: (
            -6 * q * _pos(1 - q, 6) * (3 + 18 * q + 35 * q**2)
            if d == 1
            else -22 * q * _pos(1 - q, 7) * (1 + 7 * q + 16 * q**2)
        ),
    ),
    "quintic": (
        1.0,
        lambda d: {1: 1 / 40, 2: 63 / (478 * math.pi), 3: 9 / (40 * math.pi)}[d],
        lambda q, d: _pos(3 - 3 * q, 5) - 6 * _pos(2 - 3 * q, 5) + 15 * _pos(1 - 3 * q, 5),
        lambda q, d: -15 * _pos(3 - 3 * q, 4) + 90 * _pos(2 - 3 * q, 4) - 225 * _pos(1 - 3 * q, 4),
    ),
}


def twin_w(name, dim, r, h):
    support, sigma, f, _ = TWIN_KERNELS[name]
    q = r / h
    return np.where(q < support, sigma(dim) / h**dim * f(q, dim), 0.0)


def twin_dw(name, dim, r, h):
    support, sigma, _, df = TWIN_KERNELS[name]
    q = r / h
    return np.where(q < support, sigma(dim) / h ** (dim + 1) * df(q, dim), 0.0)


SURFACE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", DIMS)
def test_twin_kernels_are_normalised_and_equal_sphkit_kernels(name, dim):
    support = TWIN_KERNELS[name][0]
    mass, _ = integrate.quad(
        lambda r: float(twin_w(name, dim, np.float64(r), 1.0)) * SURFACE[dim] * r ** (dim - 1),
        0.0,
        support,
        points=[b for b in (1 / 3, 0.5, 2 / 3) if b < support],
        epsabs=1e-14,
        epsrel=1e-13,
        limit=200,
    )
    assert abs(mass - 1.0) < 1e-10, mass
    r = np.linspace(0.0, 1.1 * support, 1001)
    k = sphkit.Kernel(name, dim)
    w0 = k.w(0.0, 1.0)
    np.testing.assert_allclose(k.w(r, 1.0), twin_w(name, dim, r, 1.0), rtol=1e-13, atol=1e-14 * w0)
    np.testing.assert_allclose(
        k.dw(r, 1.0), twin_dw(name, dim, r, 1.0), rtol=1e-12, atol=1e-13 * w0
    )
    # the twin's derivative is its own: check it against finite differences
    rr = np.linspace(0.011, 0.989 * support, 89)
    fd = (twin_w(name, dim, rr + 1e-6, 1.0) - twin_w(name, dim, rr - 1e-6, 1.0)) / 2e-6
    np.testing.assert_allclose(twin_dw(name, dim, rr, 1.0), fd, atol=1e-6 * w0)


# --------------------------------------------------------------------------------------------
# the brute-force twin: all N^2 distances, then the pairs inside each support


#: dim -> (N, periodic box lengths); the box is not cubic, to test per-axis minimum images.
TWIN_SETS = {1: (400, [1.0]), 2: (600, [1.0, 0.8]), 3: (1000, [1.0, 0.9, 1.2])}
#: kNN k of the twin runs; the Gaussian (support 3h) takes fewer so that its support stays
#: below half the box, where the minimum image is the only image (see the xfail test below).
TWIN_K = {"gaussian": {1: 8, 2: 8, 3: 4}}
SEED = 20240611


def twin_k(name, dim):
    return TWIN_K.get(name, {}).get(dim, 32)


@functools.cache
def twin_set(dim, periodic):
    """Seeded random points: uniform plus a clump (so h varies), in [0, L) or the unit box;
    masses, a two-component field and a vector field."""
    n, box = TWIN_SETS[dim]
    rng = np.random.default_rng(SEED + 10 * dim + periodic)
    length = np.array(box) if periodic else np.ones(dim)
    clump = 0.5 * length + 0.07 * rng.standard_normal((n // 4, dim))
    pos = np.concatenate([rng.random((n - n // 4, dim)) * length, clump])
    pos = np.mod(pos, length) if periodic else pos
    pos[pos >= length] = 0.0
    mass = rng.uniform(0.5, 2.0, n)
    field = np.stack([np.sin(4 * pos).sum(1), rng.standard_normal(n)], axis=1)
    vel = np.cos(3 * pos[:, ::-1]) + 0.3 * rng.standard_normal((n, dim))
    return pos, mass, field, vel, (box if periodic else None)


@functools.cache
def twin_separations(dim, periodic):
    """dx_ij = x_i - x_j (minimum image, as (n, n, dim)), r_ij and each row of r sorted."""
    pos, _, _, _, box = twin_set(dim, periodic)
    dx = pos[:, None, :] - pos[None, :, :]
    if box is not None:
        length = np.array(box)
        dx = np.where(dx > 0.5 * length, dx - length, np.where(dx < -0.5 * length, dx + length, dx))
    r = np.sqrt((dx * dx).sum(-1))
    return dx, r, np.sort(r, axis=1)


def twin_knn_h(dim, periodic, k):
    """Distance to the k-th nearest particle, the particle itself counted."""
    return twin_separations(dim, periodic)[2][:, k - 1]


def twin_given_h(dim, periodic, name):
    """Per-particle h: 1.0-1.3 times the 20th-neighbour distance (a third of it for the
    Gaussian, whose support is 3h)."""
    rng = np.random.default_rng(SEED + 7 * dim)
    h = twin_knn_h(dim, periodic, 20) * rng.uniform(1.0, 1.3, TWIN_SETS[dim][0])
    return h / TWIN_KERNELS[name][0]


def rowsum(i, values, n):
    """sum over the pairs of each particle i of values (npairs, ...) -> (n, ...)."""
    flat = values.reshape(len(i), -1)
    cols = [np.bincount(i, weights=flat[:, c], minlength=n) for c in range(flat.shape[1])]
    return np.stack(cols, axis=1).reshape(n, *values.shape[1:])


class Twin:
    """SPH sums over the pairs (i, j) with r_ij < support h_i, i itself included, as the
    docstrings of sphkit.sph define them (gather, W_ij = W(r_ij, h_i))."""

    def __init__(self, name, dim, periodic, h, rho=None):
        pos, self.mass, _, _, box = twin_set(dim, periodic)
        if box is not None:  # the precondition of a minimum-image twin
            assert TWIN_KERNELS[name][0] * h.max() < 0.5 * min(box), "support >= L/2"
        dx, r, _ = twin_separations(dim, periodic)
        self.n = len(pos)
        self.i, self.j = np.nonzero(r < TWIN_KERNELS[name][0] * h[:, None])
        self.dx, self.r = dx[self.i, self.j], r[self.i, self.j]
        hi = h[self.i]
        self.w = twin_w(name, dim, self.r, hi)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.where(self.r > 0, twin_dw(name, dim, self.r, hi) / self.r, 0.0)
        self.grad_w = s[:, None] * self.dx  # grad_i W_ij
        self.rho_sum = rowsum(self.i, self.mass[self.j] * self.w, self.n)
        self.vol = self.mass / (self.rho_sum if rho is None else rho)

    def sum(self, terms):
        """(value, rounding scale = sum of |terms|) per particle."""
        return rowsum(self.i, terms, self.n), rowsum(self.i, np.abs(terms), self.n)

    def interpolate(self, field):
        return self.sum((self.vol[self.j] * self.w)[:, None] * field[self.j])

    def gradient(self, field, form):
        """(n, c, dim) gradient of field (n, c) and the scale of its rounding errors."""
        value = field[self.j] if form == "standard" else field[self.j] - field[self.i]
        v = self.vol[self.j][:, None, None]
        g, scale = self.sum(v * value[:, :, None] * self.grad_w[:, None, :])
        if form != "corrected":
            return g, scale
        # M_ab = sum_j V_j x_ij,a (grad_i W_ij)_b; for linear A the sum is -M^T grad A
        m, m_abs = self.sum(v * self.dx[:, :, None] * self.grad_w[:, None, :])
        mt = -np.transpose(m, (0, 2, 1))
        g = np.linalg.solve(mt, np.transpose(g, (0, 2, 1))).transpose(0, 2, 1)
        # first-order perturbation of g = A^-1 S: |dg| <~ |A^-1| (|dS| + |dA| |g|)
        inv_norm = np.linalg.norm(np.linalg.inv(mt), 2, axis=(1, 2))[:, None, None]
        m_norm = np.linalg.norm(m_abs, 2, axis=(1, 2))[:, None, None]
        bound = scale.max(axis=2, keepdims=True) + m_norm * np.abs(g).max(axis=2, keepdims=True)
        return g, np.broadcast_to(inv_norm * bound, g.shape)


def twin_error(got, want, scale=None):
    """max |got - want| / scale, scale = |want| (default) or the sum's own rounding scale."""
    scale = np.abs(want) if scale is None else scale
    return float(np.max(np.abs(got - want) / np.maximum(scale, 1e-300)))


def where(periodic):
    return "periodic" if periodic else "open"


@pytest.mark.parametrize("periodic", [False, True], ids=["open", "periodic"])
@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("name", KERNELS)
def test_density_equals_brute_force(name, dim, periodic):
    pos, mass, _, _, box = twin_set(dim, periodic)
    k = twin_k(name, dim)
    h_knn = twin_knn_h(dim, periodic, k)
    rho, h = sphkit.density(pos, mass, kernel=name, k=k, boxsize=box, return_h=True)
    err_h = twin_error(h, h_knn)
    err_knn = twin_error(rho, Twin(name, dim, periodic, h_knn).rho_sum)
    h_given = twin_given_h(dim, periodic, name)
    rho_given = sphkit.density(pos, mass, h_given, kernel=name, boxsize=box)
    err_given = twin_error(rho_given, Twin(name, dim, periodic, h_given).rho_sum)
    # the smoothing_length front end gives the same kNN h
    assert np.array_equal(sphkit.smoothing_length(pos, k, boxsize=box), h)
    print(
        f"density {name} {dim}D {where(periodic)}: rel err h {err_h:.1e}, "
        f"rho (kNN h) {err_knn:.1e}, rho (given h) {err_given:.1e}"
    )
    assert max(err_h, err_knn, err_given) < TWIN_RTOL


def _curl(g):
    """Curl from a (n, dim, dim) gradient d v_a / d x_b (scales: add instead of subtract)."""
    if g.shape[2] == 2:
        return g[:, 1, 0] - g[:, 0, 1]
    return np.stack([g[:, a, b] - g[:, b, a] for a, b in [(2, 1), (0, 2), (1, 0)]], axis=1)


def _curl_scale(s):
    if s.shape[2] == 2:
        return s[:, 1, 0] + s[:, 0, 1]
    return np.stack([s[:, a, b] + s[:, b, a] for a, b in [(2, 1), (0, 2), (1, 0)]], axis=1)


@pytest.mark.parametrize("periodic", [False, True], ids=["open", "periodic"])
@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("name", SMOOTH_KERNELS)
def test_interpolate_and_gradients_equal_brute_force(name, dim, periodic):
    """Errors relative to the sum of |terms| of each estimate (the scale of its rounding
    errors), times the condition of the correction matrix for the corrected form."""
    pos, mass, field, vel, box = twin_set(dim, periodic)
    k = twin_k(name, dim)
    h_given = twin_given_h(dim, periodic, name)
    rho_given = np.random.default_rng(SEED + 3).uniform(0.5, 2.0, len(pos)) * len(pos)
    errors = {}
    for label, twin, kw in [
        ("kNN h", Twin(name, dim, periodic, twin_knn_h(dim, periodic, k)), dict(k=k)),
        (
            "given h, rho",
            Twin(name, dim, periodic, h_given, rho_given),
            dict(h=h_given, rho=rho_given),
        ),
    ]:
        common = dict(kernel=name, boxsize=box, **kw)
        got = sphkit.interpolate(pos, mass, field, **common)
        errors[f"interpolate ({label})"] = twin_error(got, *twin.interpolate(field))
        assert np.array_equal(sphkit.interpolate(pos, mass, field[:, 0], **common), got[:, 0])
        for form in sphkit.sph.GRADIENT_FORMS:
            got = sphkit.gradient(pos, mass, field, form=form, **common)
            assert got.shape == (len(pos), 2, dim)
            errors[f"{form} ({label})"] = twin_error(got, *twin.gradient(field, form))
            g, s = twin.gradient(vel, form)
            div = sphkit.divergence(pos, mass, vel, form=form, **common)
            errors[f"div {form} ({label})"] = twin_error(
                div, np.trace(g, axis1=1, axis2=2), np.trace(s, axis1=1, axis2=2)
            )
            if dim > 1:
                curl = sphkit.curl(pos, mass, vel, form=form, **common)
                errors[f"curl {form} ({label})"] = twin_error(curl, _curl(g), _curl_scale(s))
    worst = max(errors, key=errors.get)
    print(
        f"estimates {name} {dim}D {where(periodic)}: worst rel err {errors[worst]:.1e} "
        f"({worst}) of {len(errors)} estimates"
    )
    assert errors[worst] < TWIN_RTOL, errors


# --------------------------------------------------------------------------------------------
# lattices: the true density


#: Largest |rho / rho_true - 1| allowed on a periodic lattice in 1, 2 or 3D (unit spacing, unit
#: mass), per kernel: (h from the h-rho iteration with the default eta, fixed h = 2.4 spacings).
#: Set at about 1.5x the worst of the three dimensions as measured (printed by the test). The
#: lattice sum is a quadrature of the kernel, so the error depends on how smooth the kernel is
#: and where the lattice shells fall; the top-hat counts whole shells (the h-rho iteration for it
#: stops at a jump of rho(h), with the shell counted), the Wendland kernels carry their known
#: density excess at modest neighbour numbers (Dehnen & Aly 2012, Sec. 5).
LATTICE_TOL = {
    "cubic_spline": (3e-3, 3e-3),
    "gaussian": (3e-4, 5e-5),
    "top_hat": (0.4, 0.25),
    "wendland_c2": (0.03, 0.03),
    "wendland_c4": (8e-3, 0.02),
    "wendland_c6": (5e-3, 0.045),
    "quintic": (1e-4, 3e-3),
}
LATTICE_SIDE = {1: 64, 2: 32, 3: 16}


@functools.cache
def lattice(dim, side=None):
    """Integer lattice (spacing 1, box = side), so that distances and ties are exact."""
    side = LATTICE_SIDE[dim] if side is None else side
    g = np.arange(side, dtype=np.float64)
    return np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim), side


@pytest.mark.parametrize("name", KERNELS)
def test_lattice_density_is_true_density(name):
    tol_hrho, tol_fixed = LATTICE_TOL[name]
    for dim in DIMS:
        pos, side = lattice(dim)
        sol = sphkit.smoothing_length(pos, mass=1.0, kernel=name, boxsize=side, full_output=True)
        err_hrho = float(np.abs(sol.rho - 1).max())
        rho_fixed = sphkit.density(pos, 1.0, h=2.4, kernel=name, boxsize=side)
        err_fixed = float(np.abs(rho_fixed - 1).max())
        print(
            f"lattice {name} {dim}D: |rho/rho_true - 1| = {err_hrho:.2e} (h-rho, h = "
            f"{sol.h[0]:.4f}; tol {tol_hrho:.0e}), {err_fixed:.2e} (h = 2.4; tol {tol_fixed:.0e})"
        )
        assert err_hrho < tol_hrho and err_fixed < tol_fixed


def test_periodic_support_wider_than_half_the_box_is_refused():
    # the sums use only the nearest periodic image, so a support wider than half the box would
    # silently drop images (a 4^3 lattice with h = 3 spacings gave 0.929 instead of 1.0018): the
    # library must refuse it, naming h, and accept the same lattice in a box wide enough
    big, side_big = lattice(3, 16)
    small, side_small = lattice(3, 4)
    rho_big = sphkit.density(big, 1.0, h=3.0, boxsize=side_big)
    assert abs(rho_big[0] - 1.0018) < 1e-3
    with pytest.raises(ValueError, match="^h: .*half"):
        sphkit.density(small, 1.0, h=3.0, boxsize=side_small)
    with pytest.raises(ValueError, match="^h: .*half"):
        sphkit.smoothing_length(small, mass=1.0, boxsize=side_small)


# --------------------------------------------------------------------------------------------
# the Plummer sphere


def plummer(n, seed, a=1.0):
    """Positions of a Plummer sphere by inverting M(<r)/M = r^3 / (r^2 + a^2)^(3/2)."""
    rng = np.random.default_rng(seed)
    u = rng.random(n)
    r = a / np.sqrt(u ** (-2.0 / 3.0) - 1.0)
    direction = rng.standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    return r[:, None] * direction, r


def plummer_density(r, a=1.0, total_mass=1.0):
    return 3 * total_mass / (4 * np.pi * a**3) * (1 + r**2 / a**2) ** -2.5


def test_plummer_sphere():
    """Cubic spline, kNN h with k = 32, N = 1e5, 12 log-spaced radial bins over 0.1a < r < 3a
    (90 % of the particles in the range are at >= 300 per bin; the inner bins hold ~150). Binned
    density = mean of rho_i over the bin's particles, compared with the mean of the analytic
    rho(r_i) over the same particles.

    A random (Poisson) sample is biased by the self-contribution: with h the distance to the
    k-th particle (itself counted), the k - 2 particles strictly inside are uniform in the
    support and contribute (k - 2) m / V on average, while the particle itself adds
    m W(0, h) = (32/3) m / V (3D cubic spline; V = 4 pi h^3 / 3). Since E[1/V] = n / (k - 2),
    E[rho] = (k - 2 + 32/3) / (k - 2) rho_true = 1.3556 rho_true. So we test
      - rho_i - m W(0, h_i) (the unbiased estimator): median over the bins of the binned
        relative error < 5 % (measured 0.8-1.9 % over 6 seeds; the bins' own Poisson noise is
        the limit, up to 12 % in the innermost bin);
      - the raw rho_i: median of the binned ratio rho / rho_true within 2 % of 1.3556.
    """
    n, k = 100_000, 32
    pos, r = plummer(n, seed=1)
    m = 1.0 / n
    rho, h = sphkit.density(pos, m, k=k, return_h=True)
    self_term = m * sphkit.Kernel("cubic_spline", 3).w(0.0, h)
    true = plummer_density(r)
    edges = np.geomspace(0.1, 3.0, 13)
    which = np.digitize(r, edges) - 1
    raw, sub = [], []
    for b in range(12):
        s = which == b
        raw.append(rho[s].mean() / true[s].mean())
        sub.append((rho - self_term)[s].mean() / true[s].mean() - 1.0)
    raw, sub = np.array(raw), np.array(sub)
    expected = (k - 2 + 32 / 3) / (k - 2)
    with np.printoptions(precision=4, linewidth=200):
        print(f"Plummer N = {n}: bins {np.round(edges, 3)} (a)")
        print(f"  binned rel. error of rho - m W(0, h): {sub}")
        print(f"  raw binned rho / rho_true: {raw}")
    print(
        f"  rho - m W(0): median |error| {np.median(np.abs(sub)):.4f} (tol 0.05), "
        f"max {np.abs(sub).max():.4f}; raw: median ratio {np.median(raw):.4f}, Poisson "
        f"self-contribution prediction {expected:.4f} (tol 2 %)"
    )
    assert np.median(np.abs(sub)) < 0.05
    assert abs(np.median(raw) / expected - 1) < 0.02


# --------------------------------------------------------------------------------------------
# gradients of constant and linear fields


@pytest.mark.parametrize("periodic", [False, True], ids=["open", "periodic"])
@pytest.mark.parametrize("dim", DIMS)
def test_difference_gradient_of_a_constant_is_zero(dim, periodic):
    pos, mass, _, _, box = twin_set(dim, periodic)
    worst_standard = 0.0
    for name in SMOOTH_KERNELS:
        k = twin_k(name, dim)
        const = np.full(len(pos), 3.7)
        g = sphkit.gradient(pos, mass, const, kernel=name, k=k, boxsize=box)
        assert np.abs(g).max() < 1e-12 * 3.7, (name, np.abs(g).max())
        gs = sphkit.gradient(pos, mass, const, kernel=name, k=k, boxsize=box, form="standard")
        worst_standard = max(worst_standard, float(np.abs(gs).max()))
    print(
        f"constant field {dim}D: difference form max |grad| = 0 (tol 1e-12); the standard form "
        f"gives up to {worst_standard:.2e} (field 3.7, box ~1)"
    )


def _linear(pos, dim, rng):
    """A vector field A = B x + b with dim components, and its gradient B."""
    b_mat = rng.standard_normal((dim, dim))
    return pos @ b_mat.T + rng.standard_normal(dim), b_mat


@pytest.mark.parametrize("dim", DIMS)
def test_corrected_gradient_is_exact_for_linear_fields(dim):
    rng = np.random.default_rng(11)
    side = LATTICE_SIDE[dim] // 2
    grid, _ = lattice(dim, side)
    random_pos = twin_set(dim, False)[0]
    worst = {}
    for label, pos in [("open lattice", grid), ("open random points", random_pos)]:
        field, b_mat = _linear(pos, dim, rng)
        for name in SMOOTH_KERNELS:
            k = twin_k(name, dim)
            g = sphkit.gradient(pos, 1.0, field, kernel=name, k=k, form="corrected")
            err = float(np.abs(g - b_mat).max() / np.abs(b_mat).max())
            worst[(label, name)] = err
            assert err < 1e-10, (label, name, err)
    key = max(worst, key=worst.get)
    print(f"corrected gradient, linear field {dim}D: max rel err {worst[key]:.1e} at {key}")


def test_difference_gradient_of_a_linear_field_on_a_lattice():
    """Not exact: sum_j V_j x_ij grad W_ij is -c I with c != 1 on a lattice (a quadrature of
    the integral, which is -I). Reported, with a loose bound (it must at least be close)."""
    for dim in DIMS:
        pos, side = lattice(dim)
        a = np.arange(1.0, dim + 1.0)
        for name in SMOOTH_KERNELS:
            for label, h in [("h = 2.4", 2.4), ("h-rho", None)]:
                if h is None:
                    h = sphkit.smoothing_length(pos, mass=1.0, kernel=name, boxsize=side)[0]
                reach = TWIN_KERNELS[name][0] * h
                # a linear field is not periodic: use the particles a support away from the seam
                inside = np.all((pos >= reach) & (pos < side - reach), axis=1)
                g = sphkit.gradient(pos, 1.0, pos @ a, h=h, kernel=name, boxsize=side)[inside]
                err = float(np.abs(g - a).max() / np.abs(a).max())
                print(
                    f"difference form, linear field, periodic lattice {dim}D {name} {label}: "
                    f"rel err {err:.2e}"
                )
                assert err < 0.2


# --------------------------------------------------------------------------------------------
# the h-rho iteration


@pytest.mark.parametrize("dim", DIMS)
def test_h_rho_iteration_is_self_consistent_and_omega_is_drho_dh(dim):
    """h = eta (m/rho)^(1/d) to 1e-8 for the continuous kernels. The Gaussian's rho(h) jumps
    where a neighbour crosses its truncation at 3h (by m W(3h) ~ 1e-4 W(0) m); a particle whose
    root falls on such a jump stops there (1 of 400 in 1D, 1 of 600 in 2D, as measured), so
    for it 1 % of the particles may miss 1e-8, by < 1e-3. Omega = 1 + h / (d rho) drho/dh
    against central differences of rho(h_i(1 +- 1e-5)) (not for the Gaussian, whose jumps are
    not in drho/dh)."""
    pos, mass, _, _, box = twin_set(dim, True)
    if dim == 3:
        box = None  # 113 neighbours of 1000 would need supports wider than half this box
    eps = 1e-5
    for name in SMOOTH_KERNELS:
        eta = sphkit.sph.DEFAULT_ETA[name]
        sol = sphkit.smoothing_length(pos, mass=mass, kernel=name, boxsize=box, full_output=True)
        residual = np.abs(sol.h / (eta * (mass / sol.rho) ** (1 / dim)) - 1)
        off = int((residual > 1e-8).sum())
        rho = sphkit.density(pos, mass, sol.h, kernel=name, boxsize=box)
        err_rho = float(np.abs(rho / sol.rho - 1).max())
        line = (
            f"h-rho {name} {dim}D: |h / eta (m/rho)^(1/d) - 1| max {residual.max():.1e} "
            f"({off} above 1e-8), rho recomputed at h: {err_rho:.1e}"
        )
        assert err_rho < 1e-12 and len(sol.failed) == 0
        if name == "gaussian":
            assert off <= 0.01 * len(pos) and residual.max() < 1e-3
        else:
            assert off == 0
            up = sphkit.density(pos, mass, sol.h * (1 + eps), kernel=name, boxsize=box)
            down = sphkit.density(pos, mass, sol.h * (1 - eps), kernel=name, boxsize=box)
            omega_fd = 1 + (up - down) / (2 * eps * dim * sol.rho)
            err_omega = float(np.abs(sol.omega - omega_fd).max())
            line += f", |Omega - Omega_fd| = {err_omega:.1e}"
            assert err_omega < 1e-6
        assert np.array_equal(sol.neighbours, _count_inside(pos, sol.h, name, box))
        print(line)


def _count_inside(pos, h, name, box):
    offsets, _ = sphkit.KDTree(pos, boxsize=box).query_radius(r=TWIN_KERNELS[name][0] * h)
    # the ball query counts r <= reach, the kernel r < reach: no particle sits exactly on it
    return np.diff(offsets)


def test_top_hat_h_rho_stops_at_a_jump():
    """rho(h) of the top-hat is a step function: no h solves h = eta (m/rho)^(1/d); the
    iteration brackets a jump to the tolerance and reports the relation's residual there."""
    pos, mass, _, _, box = twin_set(3, True)
    sol = sphkit.smoothing_length(pos, mass=mass, kernel="top_hat", boxsize=box, full_output=True)
    residual = np.abs(sol.h / (2.4 * (mass / sol.rho) ** (1 / 3)) - 1)
    print(
        f"top-hat h-rho 3D: |h / eta (m/rho)^(1/3) - 1| median {np.median(residual):.1e}, "
        f"max {residual.max():.1e} (~ 1 / (3 N_ngb) per particle crossing the edge)"
    )
    assert residual.max() < 0.05


# --------------------------------------------------------------------------------------------
# threads, bad input, input forms


def test_one_thread_and_all_threads_agree():
    pos, mass, field, vel, box = twin_set(3, True)
    for workers in (1, -1):
        out = [
            sphkit.density(pos, mass, k=32, boxsize=box, workers=workers),
            sphkit.smoothing_length(pos, 32, boxsize=box, workers=workers),
            sphkit.smoothing_length(
                pos, mass=mass, boxsize=box, full_output=True, workers=workers
            ).omega,
            sphkit.interpolate(pos, mass, field, boxsize=box, workers=workers),
            sphkit.gradient(pos, mass, field, boxsize=box, form="corrected", workers=workers),
            sphkit.curl(pos, mass, vel, boxsize=box, workers=workers),
        ]
        if workers == 1:
            one = out
    for a, b in zip(one, out, strict=True):
        assert np.array_equal(a, b)


def test_the_kept_tree_gives_a_fresh_trees_bits_and_never_a_stale_answer():
    # consecutive calls on the same positions share one kd-tree (sphkit.sph.drop_cached_tree)
    rng = np.random.default_rng(11)
    pos = rng.random((3000, 3))
    mass = rng.uniform(0.5, 1.5, len(pos))

    def fresh(fn, *args, **kw):
        sphkit.sph.drop_cached_tree()
        return fn(*args, **kw)

    h = fresh(sphkit.smoothing_length, pos, k=32)
    rho_fresh = fresh(sphkit.density, pos, mass, h=h)
    sphkit.sph.drop_cached_tree()
    assert np.array_equal(sphkit.smoothing_length(pos, k=32), h)
    assert np.array_equal(sphkit.density(pos, mass, h=h), rho_fresh)  # on the kept tree
    assert np.array_equal(sphkit.density(pos.copy(), mass, h=h), rho_fresh)
    # an array changed in place by one ulp in one coordinate: a new tree, the new answer
    pos[1234, 2] = np.nextafter(pos[1234, 2], 2.0)
    moved = sphkit.density(pos, mass, k=32)
    assert np.array_equal(moved, fresh(sphkit.density, pos, mass, k=32))
    # the same points in another order (another tree, so other roundings), or in a periodic
    # box: their own answers
    order = rng.permutation(len(pos))
    np.testing.assert_allclose(
        sphkit.density(pos[order], mass[order], k=32), moved[order], rtol=1e-13
    )
    periodic = sphkit.density(pos, mass, k=32, boxsize=1.0)
    assert np.array_equal(periodic, fresh(sphkit.density, pos, mass, k=32, boxsize=1.0))
    assert not np.array_equal(periodic, moved)
    sphkit.sph.drop_cached_tree()


@pytest.fixture(scope="module")
def small():
    rng = np.random.default_rng(5)
    return rng.random((50, 3))


def test_bad_masses(small):
    n = len(small)
    for bad in (-1.0, 0.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="mass"):
            sphkit.density(small, bad)
        m = np.ones(n)
        m[7] = bad
        with pytest.raises(ValueError, match=r"mass\[7\]"):
            sphkit.density(small, m)
        with pytest.raises(ValueError, match="mass"):
            sphkit.smoothing_length(small, mass=m)
        with pytest.raises(ValueError, match="mass"):
            sphkit.interpolate(small, m, np.ones(n))
        with pytest.raises(ValueError, match="mass"):
            sphkit.gradient(small, m, np.ones(n))


def test_bad_smoothing_lengths(small):
    n = len(small)
    for bad in (0.0, -0.1, np.nan):
        with pytest.raises(ValueError, match="h"):
            sphkit.density(small, 1.0, h=bad)
        h = np.full(n, 0.3)
        h[3] = bad
        with pytest.raises(ValueError, match=r"h\[3\]"):
            sphkit.density(small, 1.0, h=h)
        with pytest.raises(ValueError, match=r"h\[3\]"):
            sphkit.gradient(small, 1.0, np.ones(n), h=h)
        with pytest.raises(ValueError, match=r"h0"):
            sphkit.smoothing_length(small, mass=1.0, h0=h)


def test_mismatched_lengths(small):
    n = len(small)
    with pytest.raises(ValueError, match="mass"):
        sphkit.density(small, np.ones(n - 1))
    with pytest.raises(ValueError, match="h"):
        sphkit.density(small, 1.0, h=np.ones(n + 1))
    with pytest.raises(ValueError, match="field"):
        sphkit.interpolate(small, 1.0, np.ones(n - 1))
    with pytest.raises(ValueError, match="rho"):
        sphkit.interpolate(small, 1.0, np.ones(n), rho=np.ones(n - 1))
    with pytest.raises(ValueError, match="vel"):
        sphkit.divergence(small, 1.0, np.ones((n, 2)))
    with pytest.raises(ValueError, match="mass"):
        sphkit.smoothing_length(small, mass=np.ones(2 * n))


def test_k_out_of_range(small):
    n = len(small)
    for call in (
        lambda k: sphkit.density(small, 1.0, k=k),
        lambda k: sphkit.smoothing_length(small, k),
        lambda k: sphkit.interpolate(small, 1.0, np.ones(n), k=k),
        lambda k: sphkit.gradient(small, 1.0, np.ones(n), k=k),
    ):
        for k in (n + 1, 0):
            with pytest.raises(ValueError, match="k"):
                call(k)
    assert sphkit.density(small, 1.0, k=n).shape == (n,)  # k = N is allowed


def test_unknown_kernel_and_top_hat_gradients(small):
    n = len(small)
    for call in (
        lambda: sphkit.density(small, 1.0, kernel="spline"),
        lambda: sphkit.smoothing_length(small, mass=1.0, kernel="spline"),
        lambda: sphkit.interpolate(small, 1.0, np.ones(n), kernel="spline"),
        lambda: sphkit.gradient(small, 1.0, np.ones(n), kernel="spline"),
    ):
        with pytest.raises(ValueError, match="kernel.*spline"):
            call()
    for call in (
        lambda: sphkit.gradient(small, 1.0, np.ones(n), kernel="top_hat"),
        lambda: sphkit.divergence(small, 1.0, small, kernel="top_hat"),
        lambda: sphkit.curl(small, 1.0, small, kernel="top_hat"),
    ):
        with pytest.raises(ValueError, match="kernel"):
            call()
    with pytest.raises(ValueError, match="form"):
        sphkit.gradient(small, 1.0, np.ones(n), form="sideways")


def test_non_convergence_raises_or_warns(small):
    with pytest.raises(sphkit.SmoothingLengthNotConverged, match="did not converge"):
        sphkit.smoothing_length(small, mass=1.0, max_iter=1)
    assert issubclass(sphkit.SmoothingLengthNotConverged, RuntimeError)
    with pytest.warns(RuntimeWarning, match="did not converge"):
        sol = sphkit.smoothing_length(small, mass=1.0, max_iter=1, on_fail="warn", full_output=True)
    assert len(sol.failed) > 0 and np.all(np.isfinite(sol.h)) and np.all(sol.h > 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sphkit.smoothing_length(small, mass=1.0)  # converges without a warning
    with pytest.raises(ValueError, match="on_fail"):
        sphkit.smoothing_length(small, mass=1.0, on_fail="ignore")


def test_input_forms_are_accepted(small):
    n = len(small)
    rng = np.random.default_rng(9)
    mass = rng.uniform(1, 2, n)
    field = rng.standard_normal((n, 2))
    h = sphkit.smoothing_length(small, 16)
    rho = sphkit.density(small, mass, h=h)
    grad = sphkit.gradient(small, mass, field, h=h)
    big = np.zeros((2 * n, 7))
    big[::2, 1:7:2] = small
    forms = {
        "lists": (small.tolist(), mass.tolist(), field.tolist(), h.tolist()),
        "Fortran order": tuple(np.asfortranarray(a) for a in (small, mass, field, h)),
        "strided views": (big[::2, 1:7:2], np.repeat(mass, 2)[::2], np.repeat(field, 2, 0)[::2], h),
    }
    for label, (p, m, f, hh) in forms.items():
        assert np.array_equal(sphkit.density(p, m, h=hh), rho), label
        assert np.array_equal(sphkit.gradient(p, m, f, h=hh), grad), label
        assert np.array_equal(sphkit.smoothing_length(p, 16), h), label
    # float32 inputs are converted exactly: same results as their float64 values
    p32, m32, f32 = small.astype(np.float32), mass.astype(np.float32), field.astype(np.float32)
    p64, m64, f64 = (a.astype(np.float64) for a in (p32, m32, f32))
    assert np.array_equal(sphkit.density(p32, m32, k=16), sphkit.density(p64, m64, k=16))
    assert np.array_equal(
        sphkit.gradient(p32, m32, f32, k=16, form="corrected"),
        sphkit.gradient(p64, m64, f64, k=16, form="corrected"),
    )
    assert np.array_equal(
        sphkit.smoothing_length(p32, mass=m32), sphkit.smoothing_length(p64, mass=m64)
    )
    # 1D points as a flat list
    x = np.linspace(0, 1, 20, endpoint=False)
    assert np.array_equal(
        sphkit.density(x.tolist(), 1.0, k=4), sphkit.density(x[:, None], 1.0, k=4)
    )


# --------------------------------------------------------------------------------------------
# the homework (sphkit.homework): a small run


def test_homework_runs_and_finds_the_known_numbers(tmp_path, capsys):
    from sphkit import cli, homework

    report = homework.run_homework(tmp_path, n=8000, seed=3)
    out = capsys.readouterr().out
    assert "uniform" in out and "top_hat" in out
    for name in ("homework_scatter.png", "homework_errors.png", "homework_plummer.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary files
    lattice = report["summary"]["lattice"]
    # the 32nd neighbour of a simple cubic lattice is in the shell at 2 spacings (6 points, the
    # 28th-33rd): the top-hat keeps the 27 strictly inside, 27 / (4 pi 8 / 3) = 0.8057
    assert lattice["top_hat"]["mean"] == pytest.approx(27 / (32 * math.pi / 3) - 1, abs=1e-12)
    assert abs(lattice["cubic_spline"]["mean"]) < 1e-4
    for dist in ("uniform", "jittered", "plummer"):
        assert report["top_hat_vs_knn_estimator"][dist] < 1e-12
    assert abs(report["summary"]["uniform"]["top_hat"]["mean"]) < 0.1
    assert report["summary"]["uniform"]["cubic_spline"]["mean"] > 0.2  # the self-contribution
    req = report["requirements"]
    assert abs(req["top_hat"]["integral_minus_1"]) < 1e-10
    assert abs(req["top_hat"]["delta_limit_error"][0.02]) < 1e-3
    assert req["top_hat"]["max_abs_dw_inside"] == 0 and req["top_hat"]["jump_at_support"] == 1
    args = cli.build_parser().parse_args(["homework", "--n", "1e4", "--out", str(tmp_path)])
    assert args.n == 10_000 and args.func is homework._main
