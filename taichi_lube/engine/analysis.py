"""What a run's recorded series say: the energies, the contact ranges, the summary. Reads a
:class:`~.results.CycleResult` (the recorder) and computes; writes nothing back.

Units SI, except the summary's keys, which name theirs (``_um``, ``_deg``, ``_MPa``, ``_J``).
"""

from __future__ import annotations

import numpy as np


def in_contact(F_c, nodes, threshold):
    """The steps counted in contact: |F_c| above ``threshold`` x its largest over the cycle, or,
    with ``threshold`` = 0, any node in contact (``nodes`` > 0). A load threshold keeps a
    node grazing Omega, whose share of the load is nil and depends on the grid, out of the
    ranges; the load is an integral, so the ranges it gives converge with the grid."""
    F = np.abs(np.asarray(F_c, float))
    if threshold == 0.0 or F.size == 0:
        return np.asarray(nodes) > 0
    return F > threshold * F.max() if F.max() > 0 else np.zeros(F.shape, bool)


def contact_ranges(crank, on, step):
    """[[start, end], ...] crank-angle intervals [deg] of the steps where ``on`` holds."""
    out = []
    start = None
    for d, c in zip(crank, on):
        if c and start is None:
            start = d
        if not c and start is not None:
            out.append([float(start), float(d - step)])
            start = None
    if start is not None:
        out.append([float(start), float(crank[-1])])
    return out


def energy_loss(force, velocity, dt):
    """Energy dissipated over a periodic series [J]: sum |F| |v| dt (periodic rectangle rule),
    the integral of eq. 15, int |F| |ds|."""
    return float(np.sum(np.abs(force) * np.abs(velocity)) * dt)


def energy_loss_eq17(force, step_stroke):
    """The paper's eq. 17 read as printed [J]: sum |F| s(delta beta), every step's displacement
    taken as the stroke from TDC over one crank step (a constant, docs/model.md section 5). It
    grows in proportion to the step (N steps of s(delta beta) ~ delta beta^2 each), so it is not an
    energy: only a comparison with the paper's Table 3. ``energy_loss`` is the energy."""
    return float(np.sum(np.abs(force)) * step_stroke)


def slap_events(crank, x_pin, v_pin, E_kin):
    """The piston's changes of side over a periodic cycle, as NVH engineers read its slap:
    one dict per sign change of the pin axis's lateral displacement ``x_pin`` [m] (+ toward
    anti-thrust), with ``crank_deg`` [deg] the first step on the new side and ``to`` that side.
    Its transit is the run of steps around it in which the pin moves toward the new side (the
    sign of its lateral speed ``v_pin`` [m/s]), from leaving the old side to being stopped on
    the new one by the film and contact there; ``travel_um`` is the transit's lateral travel.
    The impact is the transit's step of the largest kinetic energy ``E_kin`` [J], the energy
    the film and contact on the new side then take up: ``impact_crank_deg``, ``v_impact_m_s``
    (the pin's lateral speed there) and ``E_kin_J``."""
    crank, x, v, E = (np.asarray(a, float) for a in (crank, x_pin, v_pin, E_kin))
    n = x.size
    side = np.sign(x)
    if not side.any():
        return []
    for i in np.flatnonzero(side == 0.0):
        side[i] = side[i - 1] if side[i - 1] else side[np.flatnonzero(side)[-1]]     # on the centre: still the old side
    out = []
    for i in range(n):
        if side[i] == side[i - 1]:
            continue                    # i - 1 wraps: the series is periodic
        span = [i]
        while len(span) < n and np.sign(v[(span[-1] + 1) % n]) == side[i]:
            span.append((span[-1] + 1) % n)
        while len(span) < n and np.sign(v[span[0] - 1]) == side[i] and (span[0] - 1) % n not in span:
            span.insert(0, (span[0] - 1) % n)
        j = max(span, key=lambda m: E[m])
        out.append(dict(crank_deg=float(crank[i]), to="anti-thrust" if side[i] > 0 else "thrust",
                        travel_um=float(1e6 * abs(x[span[-1]] - x[span[0] - 1])),
                        impact_crank_deg=float(crank[j]), v_impact_m_s=float(v[j]), E_kin_J=float(E[j])))
    return out


def impact_balance(result, piston, kin) -> dict:
    """The work-energy theorem over the cycle's largest slap, from ``result``'s recorded forces
    and rates (``piston`` its dynamics.RigidPiston, ``kin`` its kinematics.CrankSlider): the
    kinetic energy gained from where the pin leaves the old side to the impact
    (``gained_J``), the work of the two equations' right-hand sides over that time, x_pin' F +
    psi' M integrated by the trapezoidal rule (``work_J``), and the impact's energy
    (``E_kin_J``). They agree where the crank step resolves the impact (docs/cycle.md)."""
    s = {k: result.array(k) for k in result.names}
    crank = np.asarray(result.crank)
    beta, omega = np.radians(crank), result.info.rpm * 2.0 * np.pi / 60.0
    rhs = piston.applied(s["F_h"] + s["F_c"], s["M_h"] + s["M_c"], s["F_f"] + s["F_fc"], s["M_f"] + s["M_fc"],
                         s["F_G"], -kin.s_ddot(beta, omega), kin.phi(beta))
    e_dot = np.array([s["e_t_dot"], s["e_b_dot"]])
    power = piston.at_depth(e_dot, piston.a) * rhs[0] + piston.tilt(e_dot) * rhs[1]
    ev = max(result.summary()["slap"], key=lambda e: e["E_kin_J"])
    j = int(np.searchsorted(crank, ev["impact_crank_deg"]))
    i, side = j, np.sign(ev["v_impact_m_s"])
    while i > 0 and np.sign(s["v_pin"][i - 1]) == side:      # back to where the pin left the old side
        i -= 1
    return dict(gained_J=float(s["E_kin"][j] - s["E_kin"][i]),
                work_J=float(np.trapezoid(power[i:j + 1], dx=result.info.dt)), E_kin_J=float(s["E_kin"][j]))


def _slap(s, crank, piston):
    """The summary's slap keys ({} where the result has no slap series: recorded before them)."""
    if "E_kin" not in s or not np.all(np.isfinite(s["E_kin"])):
        return {}
    x_pin = piston.at_depth(np.array([s["e_t"], s["e_b"]]), piston.a)
    out = dict(slap=slap_events(crank, x_pin, s["v_pin"], s["E_kin"]))
    for key, name, unit in (("E_kin", "E_kin_max", "J"), ("a_cg", "a_cg_max", "m_s2"),
                            ("psi_ddot", "psi_ddot_max", "rad_s2")):
        i = int(np.argmax(np.abs(s[key])))
        out[f"{name}_{unit}"] = float(s[key][i])
        out[f"{name}_crank_deg"] = float(crank[i])
    return out


def _band(s, crank, threshold):
    """The narrowest contact band [nodes] over the steps counted in contact (None: none, or a
    result recorded before the band was)."""
    if "contact_band" not in s:
        return None
    on = in_contact(s["F_c"], s["contact_nodes"], threshold) & (np.asarray(s["contact_band"]) > 0)
    return int(np.min(np.asarray(s["contact_band"])[on])) if on.any() else None


RESOLVED_BAND = 3
"""Nodes across a contact band that resolve it: fewer, and its pressure is a line load's,
which grows as the grid narrows the row."""


def resolved_share(s):
    """The share of the cycle's contact load, the integral of |F_c| over crank angle, carried at
    steps whose band is at least RESOLVED_BAND nodes across (None: no contact, or no band)."""
    if "contact_band" not in s:
        return None
    F = np.abs(np.asarray(s["F_c"], float))
    total = F.sum()
    if total <= 0.0:
        return None
    return float(F[np.asarray(s["contact_band"]) >= RESOLVED_BAND].sum() / total)


def summary(result) -> dict:
    """The summary of ``result`` (a CycleResult): convergence, the extremes of the film and
    the contact with their crank angles, the energies lost to film and contact friction (eq.
    15 as ``energy_loss``; eq. 17 as printed, ``energy_loss_eq17``), the contact ranges, and
    where the run's start, compliance and geometry came from."""
    s = {k: result.array(k) for k in result.names}
    crank = np.asarray(result.crank)
    out = dict(converged=bool(result.converged), failed=bool(result.failed), message=result.message,
               cycles=int(result.cycle), periodicity_errors=[float(x) for x in result.cycle_errors],
               steps=int(len(crank)), crank_step_deg=float(result.info.crank_step_deg), rpm=float(result.info.rpm),
               euler_steps_deg=list(result.euler_steps))
    if len(crank):
        i = int(np.argmin(s["h_min"]))
        out.update(
            h_min_um=float(s["h_min"][i] * 1e6), h_min_crank_deg=float(crank[i]),
            h_min_theta_deg=float(np.degrees(s["h_min_theta"][i])), h_min_y_mm=float(s["h_min_y"][i] * 1e3),
            e_t_range_um=[float(s["e_t"].min() * 1e6), float(s["e_t"].max() * 1e6)],
            e_b_range_um=[float(s["e_b"].min() * 1e6), float(s["e_b"].max() * 1e6)],
            p_h_max_MPa=float(s["p_max"].max() / 1e6),
            p_h_max_crank_deg=float(crank[int(np.argmax(s["p_max"]))]),
            F_h_max_N=float(s["F_h"][int(np.argmax(np.abs(s["F_h"])))]),
            F_h_max_crank_deg=float(crank[int(np.argmax(np.abs(s["F_h"])))]),
            F_fh_max_N=float(np.max(np.abs(s["F_f"]))),
            E_h_J=energy_loss(s["F_f"], s["v"], result.info.dt) if result.converged else float("nan"),
            p_c_max_MPa=float(s["p_c_max"].max() / 1e6),
            p_c_max_crank_deg=float(crank[int(np.argmax(s["p_c_max"]))]),
            p_c_patch_max_MPa=float(s["p_c_patch"].max() / 1e6),
            p_c_patch_crank_deg=float(crank[int(np.argmax(s["p_c_patch"]))]),
            contact_patch_mm=float(result.info.patch.size * 1e3) if result.info.patch is not None else float("nan"),
            F_c_max_N=float(s["F_c"][int(np.argmax(np.abs(s["F_c"])))]),
            F_fc_max_N=float(np.max(np.abs(s["F_fc"]))),
            mu_p=float(result.info.mu_p),
            E_c_J=energy_loss(s["F_fc"], s["v"], result.info.dt) if result.converged else float("nan"),
            contact_ranges_deg=contact_ranges(
                crank, in_contact(s["F_c"], s["contact_nodes"], result.info.contact_threshold),
                result.info.crank_step_deg),
            contact_threshold=float(result.info.contact_threshold),
            contact_band_min_nodes=_band(s, crank, result.info.contact_threshold),
            contact_band_resolved_share=resolved_share(s),
            solves_per_step=float(np.mean(s["solves"])), newton_per_step=float(np.mean(s["newton_iters"])),
            d_max_um=float(s["d_max"].max() * 1e6))
        pis = result.info.piston
        if pis is not None:
            out.update(_slap(s, crank, pis))
        if "wetted" in s:
            j = int(np.argmin(s["wetted"]))
            out.update(wetted_mean=float(np.mean(s["wetted"])), wetted_min=float(s["wetted"][j]),
                       wetted_min_crank_deg=float(crank[j]))
    geo = result.info.geometry
    if geo is not None:
        hot = geo.hot_clearance(result.info.clearance)
        out.update(clearance_cold_um=float(result.info.clearance * 1e6), clearance_hot_um=float(hot.mean() * 1e6),
                   clearance_hot_range_um=[float(hot.min() * 1e6), float(hot.max() * 1e6)])
    out["elastic"] = result.info.compliance is not None
    if result.info.compliance is not None:
        out["compliance"] = result.info.compliance
    if "E_h_J" in out:
        out["E_f_J"] = out["E_h_J"] + out["E_c_J"]
        out["E_c_over_E_f"] = out["E_c_J"] / out["E_f_J"] if out["E_f_J"] > 0 else float("nan")
        ok = result.converged
        out["E_h_eq17_J"] = energy_loss_eq17(s["F_f"], result.info.step_stroke) if ok else float("nan")
        out["E_c_eq17_J"] = energy_loss_eq17(s["F_fc"], result.info.step_stroke) if ok else float("nan")
        out["E_f_eq17_J"] = out["E_h_eq17_J"] + out["E_c_eq17_J"]
    out["start"] = result.info.start
    out["case"] = result.info.case
    return out
