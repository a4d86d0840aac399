"""Closed-form solutions of the Reynolds equation, used by the tests and the examples.

SI units. Conventions match :func:`taichi_lube.film.solve_reynolds`: the moving
surface slides at ``U`` in +x; the Couette flux is ``U h/2``.

Inclined slider (infinitely wide), x in [0, B], ``X = x/B``, gap falling from ``h0 (1+K)`` at
the inlet to ``h0`` at the outlet, ``p = 0`` at both ends:
    p = 6 mu U B / h0^2 * K X (1 - X) / ((2 + K) (1 + K (1 - X))^2)

Journal bearing, ``h = c (1 + eps cos theta)``, ``x = R theta``:
- long bearing, full Sommerfeld: p = 6 mu U R / c^2 * eps sin(th) (2 + eps cos(th)) /
  ((2 + eps^2)(1 + eps cos(th))^2); per unit length the load is perpendicular to the line of
  centres (attitude 90 deg);
- short bearing (Ocvirk), length L, z in [-L/2, L/2], p = 0 at the ends:
  p = 3 mu U / (R c^2) * (L^2/4 - z^2) eps sin(th) / (1 + eps cos(th))^3, kept where > 0
  (half Sommerfeld, 0 < theta < pi).

Squeeze film between parallel plates (infinitely wide), y in [0, L], uniform gap h(t), ``p = 0``
at both ends, full film: ``d/dy(h^3/(12 mu) dp/dy) = dh/dt`` gives
    p = 6 mu (dh/dt) / h^3 * y (y - L)

Load components are ``W_cos = iint p cos(theta) R dtheta dz`` (along the line of centres, from
the minimum gap at theta = pi toward theta = 0) and ``W_sin = iint p sin(theta) R dtheta dz``.
"""

from __future__ import annotations

import math

import numpy as np


class ReferenceSolutions:
    """Namespace of closed forms (static methods)."""

    # --- inclined slider -------------------------------------------------------------
    @staticmethod
    def slider_pressure(X, *, K, mu, U, B, h0):
        X = np.asarray(X, dtype=float)
        return 6.0 * mu * U * B / h0 ** 2 * K * X * (1.0 - X) / ((2.0 + K) * (1.0 + K * (1.0 - X)) ** 2)

    @staticmethod
    def slider_gap(X, *, K, h0):
        return h0 * (1.0 + K * (1.0 - np.asarray(X, dtype=float)))

    @staticmethod
    def slider_load(*, K, mu, U, B, h0):
        """Load per unit width [N/m]."""
        return 6.0 * mu * U * B ** 2 / (h0 ** 2 * K ** 2) * (math.log1p(K) - 2.0 * K / (2.0 + K))

    @staticmethod
    def slider_peak(*, K, mu, U, B, h0):
        """(X of the peak, peak pressure [Pa])."""
        return (1.0 + K) / (2.0 + K), 6.0 * mu * U * B / h0 ** 2 * K / (4.0 * (1.0 + K) * (2.0 + K))

    @staticmethod
    def starved_slider(X, *, K, mu, U, B, h0, h_oil):
        """The inclined slider fed a layer of oil ``h_oil`` [m] thinner than it takes
        (mass-conserving cavitation): (p [Pa], g, X_m). The inlet zone carries the layer by
        Couette flow alone (p = 0, g = h_oil/h) up to the meniscus X_m, where the full film
        starts: a shorter slider with p = 0 at both ends, whose flux U h1 h2/(h1 + h2) is the
        layer's U h_oil/2, so h(X_m) = h_oil h0/(2 h0 - h_oil). For h0 < h_oil < the flooded
        slider's 2 h0 (1 + K)/(2 + K)."""
        X = np.asarray(X, dtype=float)
        h_full = 2.0 * h0 * (1.0 + K) / (2.0 + K)
        if not h0 < h_oil < h_full:
            raise ValueError(f"h_oil={h_oil!r}: a starved slider needs h0 < h_oil < {h_full!r}")
        h_m = h_oil * h0 / (2.0 * h0 - h_oil)
        X_m = 1.0 - (h_m / h0 - 1.0) / K
        Xs = np.clip((X - X_m) / (1.0 - X_m), 0.0, 1.0)
        p = ReferenceSolutions.slider_pressure(Xs, K=h_m / h0 - 1.0, mu=mu, U=U, B=B * (1.0 - X_m), h0=h0)
        h = ReferenceSolutions.slider_gap(X, K=K, h0=h0)
        g = np.where(X < X_m, h_oil / h, 1.0)
        return np.where(X < X_m, 0.0, p), g, X_m

    # --- parallel-plate squeeze film --------------------------------------------------
    @staticmethod
    def squeeze_plates_pressure(y, *, L, mu, h, h_dot):
        y = np.asarray(y, dtype=float)
        return 6.0 * mu * h_dot / h ** 3 * y * (y - L)

    # --- long journal, full Sommerfeld ------------------------------------------------
    @staticmethod
    def sommerfeld_pressure(theta, *, eps, mu, U, R, c):
        th = np.asarray(theta, dtype=float)
        return (6.0 * mu * U * R / c ** 2 * eps * np.sin(th) * (2.0 + eps * np.cos(th))
                / ((2.0 + eps ** 2) * (1.0 + eps * np.cos(th)) ** 2))

    @staticmethod
    def sommerfeld_load(*, eps, mu, U, R, c):
        """(W_cos, W_sin) per unit length [N/m]: (0, 12 pi mu U R^2 eps/(c^2 (2+eps^2) sqrt(1-eps^2)))."""
        return 0.0, 12.0 * math.pi * mu * U * R ** 2 * eps / (c ** 2 * (2.0 + eps ** 2) * math.sqrt(1.0 - eps ** 2))

    # --- short journal, Ocvirk, half Sommerfeld ----------------------------------------
    @staticmethod
    def ocvirk_pressure(theta, z, *, eps, mu, U, R, c, L):
        th = np.asarray(theta, dtype=float)
        z = np.asarray(z, dtype=float)
        p = 3.0 * mu * U / (R * c ** 2) * (L ** 2 / 4.0 - z ** 2) * eps * np.sin(th) / (1.0 + eps * np.cos(th)) ** 3
        return np.maximum(p, 0.0)

    @staticmethod
    def ocvirk_load(*, eps, mu, U, c, L):
        """(W_cos, W_sin) [N]: (-mu U L^3 eps^2/(c^2 (1-eps^2)^2), pi mu U L^3 eps/(4 c^2 (1-eps^2)^1.5))."""
        k = mu * U * L ** 3 / c ** 2
        return -k * eps ** 2 / (1.0 - eps ** 2) ** 2, k * math.pi * eps / (4.0 * (1.0 - eps ** 2) ** 1.5)

    @staticmethod
    def short_bearing_coefficients(eps):
        """(K c/W, C c omega/W) of the short bearing, pi film, as published (for example Childs,
        *Turbomachinery Rotordynamics*, 1993, ch. 3), with ``A0 = 1/(pi^2 (1 - eps^2) + 16 eps^2)^1.5``:

            Kxx = 4 A0 (2 pi^2 + (16 - pi^2) eps^2)
            Kxy = pi A0 (pi^2 (1 - eps^2)^2 - 16 eps^4)/(eps sqrt(1 - eps^2))
            Kyx = -pi A0 (pi^2 (1 - eps^2)(1 + 2 eps^2) + 32 eps^2 (1 + eps^2))/(eps sqrt(1 - eps^2))
            Kyy = 4 A0 (pi^2 (1 + 2 eps^2) + 32 eps^2 (1 + eps^2)/(1 - eps^2))
            Cxx = 2 pi A0 sqrt(1 - eps^2)(pi^2 (1 + 2 eps^2) - 16 eps^2)/eps
            Cxy = Cyx = -8 A0 (pi^2 (1 + 2 eps^2) - 16 eps^2)
            Cyy = 2 pi A0 (pi^2 (1 - eps^2)^2 + 48 eps^2)/(eps sqrt(1 - eps^2))

        in that frame: the static load on the journal along -y, x a quarter turn behind y in the
        sense of rotation. Returned in the load's frame of ``short_bearing`` and
        ``taichi_lube.bearing`` (x along the load, y a quarter turn ahead), which is
        ``x = -y_published, y = x_published``."""
        e2 = eps * eps
        A0 = 1.0 / (math.pi ** 2 * (1.0 - e2) + 16.0 * e2) ** 1.5
        s = math.sqrt(1.0 - e2)
        k = np.array([[4.0 * A0 * (2.0 * math.pi ** 2 + (16.0 - math.pi ** 2) * e2),
                       math.pi * A0 * (math.pi ** 2 * (1.0 - e2) ** 2 - 16.0 * e2 * e2) / (eps * s)],
                      [-math.pi * A0 * (math.pi ** 2 * (1.0 - e2) * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2))
                       / (eps * s),
                       4.0 * A0 * (math.pi ** 2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2) / (1.0 - e2))]])
        cxy = -8.0 * A0 * (math.pi ** 2 * (1.0 + 2.0 * e2) - 16.0 * e2)
        cc = np.array([[2.0 * math.pi * A0 * s * (math.pi ** 2 * (1.0 + 2.0 * e2) - 16.0 * e2) / eps, cxy],
                       [cxy, 2.0 * math.pi * A0 * (math.pi ** 2 * (1.0 - e2) ** 2 + 48.0 * e2) / (eps * s)]])
        P = np.array([[0.0, 1.0], [-1.0, 0.0]])       # columns: the load frame's x and y in the published one
        return P.T @ k @ P, P.T @ cc @ P

    @staticmethod
    def short_bearing(eps, *, mu, omega, R, c, L):
        """The short bearing's (Ocvirk's) load and its stiffness and damping, half-Sommerfeld.

        Fixed axes (X, Y), theta from X in the journal's sense of rotation; the journal's centre
        at (X, Y), so ``h = c - X cos(theta) - Y sin(theta)``, here at (-eps c, 0): the largest gap
        at theta = 0. Without the circumferential flow, ``p = 6 mu/h^3 (z^2 - L^2/4) S`` with
        ``S = (omega/2) dh/dtheta + dh/dt``; integrated over z, ``P = -mu L^3 S/h^3``, kept where
        it is positive (a pi film: S < 0 on half the circle). The film's force on the journal is
        ``F = -R int P (cos, sin) dtheta``; K = -dF/d(X, Y) and C = -dF/d(dX/dt, dY/dt) by
        differentiating under the integral (P = 0 where the pi film ends, so its ends moving
        adds nothing), each by adaptive quadrature. Returns (W [N], attitude [deg], K [N/m],
        C [N s/m]) with K and C in the load's frame: x along the static load on the journal,
        y a quarter turn ahead of it in the sense of rotation (the journal's centre lies the
        attitude angle ahead of the load). A numerical oracle independent of the film solver and
        of ``short_bearing_coefficients``; its load is Ocvirk's closed form (``ocvirk_load``)."""
        from scipy.integrate import quad

        X, Y = -eps * c, 0.0

        def S_and_h(th):
            h = c - X * np.cos(th) - Y * np.sin(th)
            return 0.5 * omega * (X * np.sin(th) - Y * np.cos(th)), h

        # S = A sin + B cos < 0 on (pi - beta, 2 pi - beta)
        A, B = 0.5 * omega * X, -0.5 * omega * Y
        beta = math.atan2(B, A)
        lo, hi = math.pi - beta, 2.0 * math.pi - beta

        def integral(f):
            return quad(f, lo, hi, epsabs=0.0, epsrel=1e-12, limit=200)[0]

        F = np.array([-R * integral(lambda t, k=k: -mu * L ** 3 * S_and_h(t)[0] / S_and_h(t)[1] ** 3
                                    * (math.cos(t), math.sin(t))[k]) for k in (0, 1)])
        # d(S/h^3)/dq = S_q/h^3 - 3 S h_q/h^4 for q in (X, Y, Xdot, Ydot)
        derivs = (lambda t: (0.5 * omega * math.sin(t), -math.cos(t)),
                  lambda t: (-0.5 * omega * math.cos(t), -math.sin(t)),
                  lambda t: (-math.cos(t), 0.0),
                  lambda t: (-math.sin(t), 0.0))
        J = np.empty((2, 4))
        for j, dq in enumerate(derivs):
            for k in (0, 1):
                def f(t, dq=dq, k=k):
                    S, h = S_and_h(t)
                    Sq, hq = dq(t)
                    return -mu * L ** 3 * (Sq / h ** 3 - 3.0 * S * hq / h ** 4) * (math.cos(t), math.sin(t))[k]
                J[k, j] = -R * integral(f)
        W_ext = -F                                   # the load the film carries
        W = float(np.hypot(*W_ext))
        ex = W_ext / W
        Q = np.column_stack([ex, [-ex[1], ex[0]]])   # load frame: x along W, y ahead of it
        K, C = -J[:, :2], -J[:, 2:]
        attitude = math.degrees(math.atan2(W_ext[1], -W_ext[0]))  # from the line of centres (-X)
        return W, abs(attitude), Q.T @ K @ Q, Q.T @ C @ Q

    # --- 1-D steady JFO, flooded inlet -----------------------------------------------
    @staticmethod
    def jfo_1d(x, h, *, U):
        """Semi-analytic 1-D steady JFO solution for a gap with several lobes.

        ``h`` sampled densely on ``x`` (U > 0, inlet at x[0] with p = 0 and g = 1, outlet
        cavitated). In full film ``h^3/(12 mu) p' = U h/2 - q``. The first lobe fixes the flux
        q by the Swift-Stieber rupture (p = 0 and p' = 0, i.e. h = 2q/U, after its minimum);
        in a cavity ``g h = 2q/U``; each later lobe re-forms at the front x_f where
        ``int_{x_f}^{x_r} (U h/2 - q)/h^3 dx = 0`` up to its own rupture x_r. Returns
        ``(q, [(start, rupture), ...])`` in the units of x and h (viscosity drops out).
        """
        from scipy.integrate import cumulative_trapezoid
        from scipy.optimize import brentq

        x = np.asarray(x, float)
        h = np.asarray(h, float)
        dh = np.diff(h)
        # local minima (lobe centres) and maxima (lobe boundaries) of h
        mins = [i for i in range(1, len(h) - 1) if dh[i - 1] < 0 <= dh[i]]
        maxs = [0] + [i for i in range(1, len(h) - 1) if dh[i - 1] > 0 >= dh[i]] + [len(h) - 1]

        def rupture(i_min, hstar):
            j = i_min + np.argmax(h[i_min:] >= hstar)
            # linear interpolation between samples j-1 and j
            t = (hstar - h[j - 1]) / (h[j] - h[j - 1])
            return x[j - 1] + t * (x[j] - x[j - 1])

        def integral(a, b, q):
            xs = np.linspace(a, b, 20001)
            hs = np.interp(xs, x, h)
            return cumulative_trapezoid((U * hs / 2 - q) / hs ** 3, xs)[-1]

        def lobe1(q):
            return integral(x[0], rupture(mins[0], 2 * q / U), q)

        q = brentq(lobe1, U * h[mins[0]] / 2 * (1 + 1e-9), U * h[0] / 2 * (1 - 1e-9), xtol=1e-16, rtol=1e-14)
        lobes = [(x[0], rupture(mins[0], 2 * q / U))]
        hstar = 2 * q / U
        for i_min in mins[1:]:
            if h[i_min] >= hstar:
                continue  # no reformation: the cavity fills this lobe without closing
            xr = rupture(i_min, hstar)
            i_max = max(m for m in maxs if m < i_min)
            a = x[i_max]
            if integral(a, xr, q) < 0:
                raise ValueError("front would lie upstream of the lobe's maximum gap")
            xf = brentq(lambda s: integral(s, xr, q), a, x[i_min], xtol=1e-14)
            lobes.append((xf, xr))
        return q, lobes

    # --- thick-walled cylinder (Lame), plane strain ------------------------------------------
    @staticmethod
    def lame_radial_displacement(r, a, b, *, p_in, p_out, E, nu):
        """Radial displacement [m] at radius ``r`` of a thick cylinder ``a <= r <= b`` under
        internal and external pressures [Pa], in plane strain (no axial strain).

        sigma_r = A - B/r^2, sigma_t = A + B/r^2 with sigma_r(a) = -p_in, sigma_r(b) = -p_out;
        u = r eps_t = (1 + nu)/E [(1 - 2 nu) A r + B/r].
        """
        A = (p_in * a ** 2 - p_out * b ** 2) / (b ** 2 - a ** 2)
        B = (p_in - p_out) * a ** 2 * b ** 2 / (b ** 2 - a ** 2)
        return (1 + nu) / E * ((1 - 2 * nu) * A * r + B / r)

    # --- a sinusoidal wave pressed on an elastic half-plane (Westergaard; Johnson 1985, 13.2) --
    @staticmethod
    def wavy_contact_mean_gap(p_mean, *, amplitude, wavelength, E_star, n_modes=4000, n_quad=20001):
        """Mean gap [m] between a flat and the wave ``Omega (1 - cos 2 pi x/lambda)`` pressed on
        it at mean pressure ``p_mean`` [Pa] (0 < p_mean <= p* = pi E* Omega/lambda), from the
        contact pressure of the partial contact,

            p(x) = 2 p_mean cos(pi x/lambda) sqrt(sin^2 psi - sin^2(pi x/lambda)) / sin^2 psi,
            |x| <= a,  p_mean = p* sin^2 psi,  psi = pi a/lambda,

        by its Fourier series: a cosine term P_n of wavenumber k_n = 2 pi n/lambda lowers the
        crest by 2 P_n/(E* k_n) against the mean plane, so the mean gap is
        ``Omega - sum_n P_n lambda/(pi E* n)``. Independent of the closed form s (1 - ln s)
        (``solid.contact``, "westergaard"): a numerical series from the pressure alone."""
        p_star = np.pi * E_star * amplitude / wavelength
        s = p_mean / p_star
        if not 0.0 < s <= 1.0:
            raise ValueError(f"p_mean={p_mean!r} Pa: expected 0 < p_mean <= p* = {p_star:.6g} Pa")
        psi = np.arcsin(np.sqrt(s))
        t = np.linspace(-np.pi / 2, np.pi / 2, n_quad)[1:-1]     # sin(pi x/lambda) = sin psi sin t
        x = np.arcsin(np.sin(psi) * np.sin(t)) / np.pi             # x/lambda
        w = 2.0 * s * np.cos(t) ** 2 / np.pi                       # p/p* dx/dt, in units of lambda
        dt = t[1] - t[0]
        n = np.arange(1, n_modes + 1)
        P_n = 2.0 * (np.cos(2.0 * np.pi * n[:, None] * x[None, :]) @ w) * dt   # [p*]
        return amplitude - p_star * wavelength / (np.pi * E_star) * float(np.sum(P_n / n))
