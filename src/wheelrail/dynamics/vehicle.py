r"""Vehicle equations of lateral motion: wheelsets, bogie frames, carbody, linear suspension.

Conventions (the same everywhere in wheelrail)
------------------------------------------------
* Track frame moving at the running speed V: x forward, y to the left, z up; yaw ψ positive
  anticlockwise seen from above. SI units inside (m, s, kg, N, rad).
* Wheelset k = 1, 2, … counted from the front of the vehicle. Wheel j = 1 is the **right**
  wheel (y = −A), j = 2 the **left** wheel (y = +A); with ψ anticlockwise this makes the
  paper's eq. (5) (``V cos ψ + ψ̇ A``, wheel 1) and eq. (6) (``− ψ̇ A``, wheel 2) hold as printed.
  Contact i = 1 is the tread (main) contact, i = 2 the flange (crest) contact, so the paper's
  N_ijk is ``N{i}`` of wheel j of wheelset k.
* Longitudinal positions x of wheelsets (in their bogie) and bogies (in the carbody) are
  positive forward.

Degrees of freedom
------------------
Each body with its own lateral DOFs has lateral displacement y and yaw ψ: the carbody, each
bogie frame, and each wheelset that is not rigidly mounted. A wheelset mounted ``rigid`` in
its bogie follows it: ``y_w = y_b + x_w ψ_b``, ``ψ_w = ψ_b`` (a rigid bogie); on a curve these
are relative to the bogie's local track, and relative to its own the wheelset loses the
versine and the heading difference (:meth:`VehicleModel.track_inputs`). Every wheelset
also has its spin φ̇_k (angular velocity about its axle, paper Fig. 6) as a DOF, driven by a
traction torque that holds the running speed (``T = r0·F_t``, with F_t the axle's share of the
running resistance, ``w = c0 + c1 V + c2 V²`` in N per kN of weight).

The kinematics are linear in the generalised coordinates q (``y_w = B_y q``, ``ψ_w = B_ψ q``),
so the mass matrix ``M = Σ Bᵀ diag(m, I) B`` and the suspension matrices
``K = Σ G_yᵀ k_y G_y + G_ψᵀ k_ψ G_ψ`` (same for C) are constant and assembled once per run.
Suspension elements act on the relative lateral displacement at the attachment point and the
relative yaw of two bodies (or of a body and the track frame, which moves at V on the track
centre line). Equations of motion::

    M q̈ = Σ_k B_kᵀ [F_y,k, M_z,k] − K q − C q̇,       I_y,k φ̈_k = T_k + T_contact,k

State vector: ``[q, q̇, φ̇]`` (names from :meth:`VehicleModel.state_names`).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from ..contact.wheelset import WheelContact, wheelset_contact
from ..contact.base import AbstractContactGeometry, AbstractCreepLaw
from ..contact.flange import FlangeContact

__all__ = [
    "Bodies",
    "Suspension",
    "Wheelsets",
    "Traction",
    "VehicleModel",
    "RunArgs",
    "TrackInputs",
    "vector_field",
    "PARENT_TRACK",
    "PARENT_NONE",
    "PARENT_CARBODY",
    "strongly_typed",
]

PARENT_TRACK = -1  # tied to the track frame moving at V
PARENT_NONE = -2  # free (no suspension element)
PARENT_CARBODY = -3  # a bogie hung from the carbody


def strongly_typed(tree):
    """``tree`` with every floating-point array leaf strongly typed. ``jnp.asarray(0.2)`` is
    *weakly* typed, and a parameter set later (:func:`~wheelrail.dynamics.parameters.
    set_parameter`) is not: jitted functions of the model would then compile again for every
    parameter changed, as the signature differs. Values are unchanged."""
    return jax.tree.map(
        lambda x: jnp.asarray(x, dtype=x.dtype) if eqx.is_inexact_array(x) else x, tree)


class Wheelsets(eqx.Module):
    """Per-wheelset arrays, shape (n_wheelsets,): mass [kg], yaw_inertia [kg m²],
    spin_inertia (about the axle, including the drive referred to the axle) [kg m²],
    wheel_load Q (static vertical load per wheel) [N], x position in the parent [m]."""

    mass: jnp.ndarray
    yaw_inertia: jnp.ndarray
    spin_inertia: jnp.ndarray
    wheel_load: jnp.ndarray
    x: jnp.ndarray


class Bodies(eqx.Module):
    """Rigid bodies (bogie frames or the carbody): mass [kg], yaw_inertia [kg m²], x position in
    the parent [m]; arrays of shape (n,)."""

    mass: jnp.ndarray
    yaw_inertia: jnp.ndarray
    x: jnp.ndarray


class Suspension(eqx.Module):
    """Linear suspension between a body and its parent, totals per body (both sides):
    lateral stiffness k_y [N/m] and damping c_y [N s/m], yaw stiffness k_psi [N m/rad] and
    damping c_psi [N m s/rad]; arrays of shape (n,)."""

    k_y: jnp.ndarray
    c_y: jnp.ndarray
    k_psi: jnp.ndarray
    c_psi: jnp.ndarray


class Traction(eqx.Module):
    """Running resistance ``w = c0 + c1 V + c2 V²`` [N per kN of weight, V in m/s] that the
    traction torque balances, shared equally by the wheelsets."""

    c0: jnp.ndarray
    c1: jnp.ndarray
    c2: jnp.ndarray


class Assembled(NamedTuple):
    m_inv: jnp.ndarray  # (nq, nq)
    k: jnp.ndarray  # (nq, nq)
    c: jnp.ndarray  # (nq, nq)
    b_y: jnp.ndarray  # (nw, nq)
    b_psi: jnp.ndarray  # (nw, nq)
    # for track inputs (curves): every body's rows, mass, yaw inertia, position X in the vehicle
    body_by: jnp.ndarray  # (nb_all, nq)
    body_bp: jnp.ndarray  # (nb_all, nq)
    body_m: jnp.ndarray  # (nb_all,)
    body_i: jnp.ndarray  # (nb_all,)
    body_x: jnp.ndarray  # (nb_all,)
    body_xp: jnp.ndarray  # (nb_all,) X whose track yaw the body follows (a rigid wheelset's bogie)
    # every suspension element: rows of its deflection, stiffness/damping, child/parent X
    el_gy: jnp.ndarray  # (ne, nq)
    el_gp: jnp.ndarray  # (ne, nq)
    el_k: jnp.ndarray  # (ne, 2): k_y, k_psi
    el_c: jnp.ndarray  # (ne, 2): c_y, c_psi
    el_x: jnp.ndarray  # (ne, 2): X of the child, X of the parent
    ws_x: jnp.ndarray  # (nw,) X of every wheelset
    # (nw,) X of the body whose local track a wheelset's rows b_y, b_psi refer to: the bogie
    # for a rigidly mounted wheelset, else the wheelset itself (track_inputs: heading, versine)
    ws_ref_x: jnp.ndarray


class TrackInputs(NamedTuple):
    """Track quantities at the bodies' positions at one time (or a batch of times): see
    :mod:`wheelrail.track.layout`. ``gen`` (…, nq): generalised forces from the track (centrifugal
    less gravity, transition yaw inertia, pre-deflected suspension); per wheelset (…, nw):
    ``y_p``, ``vy_p`` rail offset and its rate, ``kappa`` curvature; ``y_g``, ``psi_g`` and
    their rates ``vy_g``, ``vpsi_g``: the versine and heading of the local track at a rigidly
    mounted wheelset relative to that at its bogie (zero for wheelsets with their own DOFs)."""

    gen: jnp.ndarray
    y_p: jnp.ndarray
    vy_p: jnp.ndarray
    kappa: jnp.ndarray
    s_ws: jnp.ndarray
    blade: tuple | None = None  # (w, r, γ3, k_b) per wheel in a switch panel (turnout.py)
    y_g: jnp.ndarray | float = 0.0
    vy_g: jnp.ndarray | float = 0.0
    psi_g: jnp.ndarray | float = 0.0
    vpsi_g: jnp.ndarray | float = 0.0


class VehicleModel(eqx.Module):
    """A railway vehicle for lateral dynamics on straight track (see module docstring).

    Topology (static): ``wheelset_parent[k]`` is a bogie index, :data:`PARENT_TRACK` or
    :data:`PARENT_NONE`; ``wheelset_rigid[k]`` mounts wheelset k rigidly in its bogie;
    ``bogie_parent[i]`` is :data:`PARENT_CARBODY`, :data:`PARENT_TRACK` or
    :data:`PARENT_NONE`."""

    wheelsets: Wheelsets
    primary: Suspension
    bogies: Bodies
    secondary: Suspension
    carbody: Bodies
    geometry: AbstractContactGeometry
    creep: AbstractCreepLaw
    flange: FlangeContact
    traction: Traction
    wheelset_parent: tuple = eqx.field(static=True)
    wheelset_rigid: tuple = eqx.field(static=True)
    bogie_parent: tuple = eqx.field(static=True)
    has_carbody: bool = eqx.field(static=True)
    name: str = eqx.field(static=True, default="vehicle")

    # ------------------------------------------------------------------ layout
    @property
    def n_wheelsets(self) -> int:
        return len(self.wheelset_parent)

    @property
    def n_bogies(self) -> int:
        return len(self.bogie_parent)

    def _dof_bodies(self):
        """Ordered (kind, index) of the bodies that own lateral DOFs."""
        bodies = [("carbody", 0)] if self.has_carbody else []
        bodies += [("bogie", i) for i in range(self.n_bogies)]
        bodies += [("ws", k) for k in range(self.n_wheelsets) if not self.wheelset_rigid[k]]
        return bodies

    def _dof_index(self):
        return {b: 2 * n for n, b in enumerate(self._dof_bodies())}

    @property
    def n_q(self) -> int:
        return 2 * len(self._dof_bodies())

    @property
    def n_state(self) -> int:
        return 2 * self.n_q + self.n_wheelsets

    def body_label(self, kind, i):
        return "carbody" if kind == "carbody" else f"{kind}{i + 1}"

    def state_names(self) -> list[str]:
        """Names of the state vector's entries, e.g. ``ws1.y``, ``bogie1.vpsi``, ``ws3.omega``."""
        bodies = [self.body_label(*b) for b in self._dof_bodies()]
        pos = [f"{b}.{c}" for b in bodies for c in ("y", "psi")]
        vel = [f"{b}.{c}" for b in bodies for c in ("vy", "vpsi")]
        return pos + vel + [f"ws{k + 1}.omega" for k in range(self.n_wheelsets)]

    # ------------------------------------------------------------ assembly
    def _body_rows(self, kind, i, idx, nq):
        """Rows (B_y, B_ψ) giving a body's lateral displacement and yaw from q."""
        zeros = jnp.zeros(nq)
        if kind == "ws" and self.wheelset_rigid[i]:
            p = self.wheelset_parent[i]
            by, bp = self._body_rows("bogie", p, idx, nq)
            return by + self.wheelsets.x[i] * bp, bp
        j = idx[(kind, i)]
        return zeros.at[j].set(1.0), zeros.at[j + 1].set(1.0)

    def assemble(self) -> Assembled:
        """Mass matrix inverse, suspension stiffness/damping and wheelset kinematic rows."""
        nq, idx = self.n_q, self._dof_index()
        rows = lambda kind, i: self._body_rows(kind, i, idx, nq)  # noqa: E731
        m = jnp.zeros((nq, nq))
        k = jnp.zeros((nq, nq))
        c = jnp.zeros((nq, nq))

        def add_mass(m, by, bp, mass, inertia):
            return m + mass * jnp.outer(by, by) + inertia * jnp.outer(bp, bp)

        bodies, elements = [], []

        def add_element(k, c, gy, gp, s: Suspension, n, x_child, x_parent):
            k = k + s.k_y[n] * jnp.outer(gy, gy) + s.k_psi[n] * jnp.outer(gp, gp)
            c = c + s.c_y[n] * jnp.outer(gy, gy) + s.c_psi[n] * jnp.outer(gp, gp)
            elements.append((gy, gp, jnp.stack([s.k_y[n], s.k_psi[n]]),
                             jnp.stack([s.c_y[n], s.c_psi[n]]), jnp.stack([x_child, x_parent])))
            return k, c

        zero = jnp.zeros(())
        if self.has_carbody:
            by, bp = rows("carbody", 0)
            m = add_mass(m, by, bp, self.carbody.mass[0], self.carbody.yaw_inertia[0])
            bodies.append((by, bp, self.carbody.mass[0], self.carbody.yaw_inertia[0], zero, zero))
        for i in range(self.n_bogies):
            by, bp = rows("bogie", i)
            m = add_mass(m, by, bp, self.bogies.mass[i], self.bogies.yaw_inertia[i])
            xb = self.bogies.x[i]
            bodies.append((by, bp, self.bogies.mass[i], self.bogies.yaw_inertia[i], xb, xb))
            parent = self.bogie_parent[i]
            if parent == PARENT_CARBODY:
                cy, cp = rows("carbody", 0)
                gy, gp = by - (cy + self.bogies.x[i] * cp), bp - cp
                k, c = add_element(k, c, gy, gp, self.secondary, i, xb, zero)
            elif parent == PARENT_TRACK:
                k, c = add_element(k, c, by, bp, self.secondary, i, xb, xb)
        b_y, b_p, ws_x, ws_ref_x = [], [], [], []
        for w in range(self.n_wheelsets):
            by, bp = rows("ws", w)
            b_y.append(by)
            b_p.append(bp)
            m = add_mass(m, by, bp, self.wheelsets.mass[w], self.wheelsets.yaw_inertia[w])
            parent = self.wheelset_parent[w]
            xw = self.wheelsets.x[w] + (self.bogies.x[parent] if parent >= 0 else 0.0)
            ws_x.append(xw)
            xr = self.bogies.x[parent] if self.wheelset_rigid[w] else xw
            ws_ref_x.append(xr)
            bodies.append((by, bp, self.wheelsets.mass[w], self.wheelsets.yaw_inertia[w], xw, xr))
            if self.wheelset_rigid[w]:
                continue
            if parent >= 0:
                py, pp = rows("bogie", parent)
                gy, gp = by - (py + self.wheelsets.x[w] * pp), bp - pp
                k, c = add_element(k, c, gy, gp, self.primary, w, xw, self.bogies.x[parent])
            elif parent == PARENT_TRACK:
                k, c = add_element(k, c, by, bp, self.primary, w, xw, xw)
        if elements:
            el = [jnp.stack([e[i] for e in elements]) for i in range(5)]
        else:
            el = [jnp.zeros((0, nq)), jnp.zeros((0, nq)), jnp.zeros((0, 2)), jnp.zeros((0, 2)),
                  jnp.zeros((0, 2))]
        bd = [jnp.stack([jnp.asarray(b[i], dtype=float) for b in bodies]) for i in range(6)]
        return Assembled(jnp.linalg.inv(m), k, c, jnp.stack(b_y), jnp.stack(b_p),
                         bd[0], bd[1], bd[2], bd[3], bd[4], bd[5], el[0], el[1], el[2], el[3], el[4],
                         jnp.stack([jnp.asarray(x, dtype=float) for x in ws_x]),
                         jnp.stack([jnp.asarray(x, dtype=float) for x in ws_ref_x]))

    def track_inputs(self, asm: Assembled, track, speed, s_ref) -> TrackInputs:
        """Track quantities for the reference position ``s_ref`` (scalar or (nt,)): see
        :mod:`wheelrail.track.layout` for the equations (centrifugal and gravity forces, transition
        yaw inertia, suspension pre-deflection by heading and versine, rail offsets)."""
        from ..track.layout import GRAVITY

        s_ref = jnp.asarray(s_ref, dtype=float)[..., None]
        sb = s_ref + asm.body_x  # (..., nb)
        a_nc = speed * speed * track.curvature(sb) - GRAVITY * jnp.sin(track.cant_angle(sb))
        gen = -(a_nc * asm.body_m) @ asm.body_by
        # transition yaw inertia: a rigidly mounted wheelset yaws with its bogie (body_xp)
        sbp = s_ref + asm.body_xp
        gen = gen - (speed * speed * track.curvature_rate(sbp) * asm.body_i) @ asm.body_bp
        sc, sp = s_ref + asm.el_x[:, 0], s_ref + asm.el_x[:, 1]
        th_c, th_p = track.heading(sc), track.heading(sp)
        dpsi = th_c - th_p
        dy = track.lateral(sc) - track.lateral(sp) - th_p * (sc - sp)
        vdpsi = speed * (track.curvature(sc) - track.curvature(sp))
        vdy = speed * (th_c - th_p - track.curvature(sp) * (sc - sp))
        f_y = asm.el_k[:, 0] * dy + asm.el_c[:, 0] * vdy
        f_p = asm.el_k[:, 1] * dpsi + asm.el_c[:, 1] * vdpsi
        gen = gen - f_y @ asm.el_gy - f_p @ asm.el_gp
        s_ws = s_ref + asm.ws_x
        y_p, slope = track.rail_offset(s_ws)
        # a rigidly mounted wheelset's rows give its displacement and yaw relative to the local
        # track at its bogie (s_r); relative to its own local track they lose the heading
        # difference and the versine, the same geometry as a pre-deflected suspension element
        y_g = vy_g = psi_g = vpsi_g = 0.0
        if any(self.wheelset_rigid):  # (elastic wheelsets: nothing to add, bitwise unchanged)
            rigid = jnp.asarray(self.wheelset_rigid, dtype=float)
            s_r = s_ref + asm.ws_ref_x
            th_w, th_r = track.heading(s_ws), track.heading(s_r)
            psi_g = rigid * (th_w - th_r)
            y_g = rigid * (track.lateral(s_ws) - track.lateral(s_r) - th_r * (s_ws - s_r))
            vpsi_g = rigid * speed * (track.curvature(s_ws) - track.curvature(s_r))
            vy_g = rigid * speed * (th_w - th_r - track.curvature(s_r) * (s_ws - s_r))
        blade = None
        to = track.turnout
        if to is not None:
            w, r = to.protrusion(s_ws), to.recess(s_ws)
            far, none = jnp.full_like(w, -1.0), jnp.zeros_like(r)
            pair = (lambda a, b: jnp.stack([a, b], axis=-1))  # noqa: E731  wheels j = 1, 2
            if to.side == -1:
                blade = (pair(w, far), pair(r, none), to.blade_angle, to.blade_stiffness)
            else:
                blade = (pair(far, w), pair(none, r), to.blade_angle, to.blade_stiffness)
        return TrackInputs(gen=gen, y_p=y_p, vy_p=speed * slope, kappa=track.curvature(s_ws),
                           s_ws=s_ws, blade=blade, y_g=y_g, vy_g=vy_g, psi_g=psi_g,
                           vpsi_g=vpsi_g)

    # ------------------------------------------------------------ physics
    def traction_torque(self, speed):
        """Traction torque per wheelset [N m] that balances the running resistance at V."""
        t = self.traction
        w = t.c0 + t.c1 * speed + t.c2 * speed * speed  # N/kN
        weight_kn = 2.0 * jnp.sum(self.wheelsets.wheel_load) / 1000.0
        return jnp.full(self.n_wheelsets, w * weight_kn / self.n_wheelsets * self.geometry.r0)

    def split_state(self, y):
        nq = self.n_q
        return y[..., :nq], y[..., nq : 2 * nq], y[..., 2 * nq :]

    def wheelset_kinematics(self, asm: Assembled, y, trk: TrackInputs | None = None):
        """Lateral displacement, yaw and their rates of every wheelset, each (..., nw); on a
        track (``trk``) relative to each wheelset's own local track (a rigidly mounted one's
        rows refer to its bogie's: minus the versine and the heading difference)."""
        q, qd, _ = self.split_state(y)
        yw, pw, vyw, vpw = q @ asm.b_y.T, q @ asm.b_psi.T, qd @ asm.b_y.T, qd @ asm.b_psi.T
        if trk is not None:
            yw, pw, vyw, vpw = yw - trk.y_g, pw - trk.psi_g, vyw - trk.vy_g, vpw - trk.vpsi_g
        return yw, pw, vyw, vpw

    def contact(self, asm: Assembled, speed, y, trk: TrackInputs | None = None) -> WheelContact:
        """Contact quantities of all wheels for state ``y`` (any leading batch shape). On a
        track (``trk``), y and ψ are relative to the local track: the rail offset y_p enters
        the shift and ẏ_p the lateral creepage (eq. 7), and the absolute yaw rate ψ̇ + Vκ the
        longitudinal creepages (eqs. 5–6) and the flange sliding speed."""
        yw, pw, vyw, vpw = self.wheelset_kinematics(asm, y, trk)
        omega = self.split_state(y)[2]
        blade = None
        if trk is not None:  # the rail offset, and the absolute yaw rate for eqs. (5)-(6)
            yw, vyw, vpw = yw - trk.y_p, vyw - trk.vy_p, vpw + speed * trk.kappa
            blade = trk.blade
        return wheelset_contact(
            self.geometry, self.creep, self.flange, self.wheelsets.wheel_load,
            speed, yw, pw, vyw, vpw, omega, blade=blade,
        )

    def rhs(self, asm: Assembled, speed, y, trk: TrackInputs | None = None):
        """Time derivative of the state ``y`` (shape (n_state,)), on straight track or with the
        track inputs ``trk`` (:meth:`track_inputs`)."""
        q, qd, omega = self.split_state(y)
        con = self.contact(asm, speed, y, trk)
        gen = asm.b_y.T @ con.Fy + asm.b_psi.T @ con.Mz - asm.k @ q - asm.c @ qd
        if trk is not None:
            gen = gen + trk.gen
        qdd = asm.m_inv @ gen
        omd = (self.traction_torque(speed) + con.Ty) / self.wheelsets.spin_inertia
        return jnp.concatenate([qd, qdd, omd])

    def initial_state(self, speed, **init) -> jnp.ndarray:
        """Centred state with every wheelset spinning at V/r0; ``init`` sets named entries
        (see :meth:`state_names`), e.g. ``initial_state(30.0, **{"ws1.y": 0.005})``."""
        names = self.state_names()
        y0 = jnp.zeros(self.n_state).at[2 * self.n_q :].set(speed / self.geometry.r0)
        for key, val in init.items():
            if key not in names:
                raise KeyError(f"unknown state '{key}'; known: {', '.join(names)}")
            y0 = y0.at[names.index(key)].set(val)
        return y0

    def run_args(self, speed, track=None, s0=0.0) -> RunArgs:
        """Arguments of :func:`vector_field`: straight track (``track=None``) or a
        :class:`wheelrail.track.layout.Track`, with the vehicle's reference point at ``s0 + V t``."""
        return RunArgs(self, jnp.asarray(speed, dtype=float), self.assemble(), track,
                       jnp.asarray(s0, dtype=float))


class RunArgs(eqx.Module):
    """``args`` of :func:`vector_field`: the model, the running speed, the assembled
    matrices (assembled once per run, outside the integrator's loop), the track (None:
    straight and perfect) and the start position s0 of the vehicle's reference point."""

    model: VehicleModel
    speed: jnp.ndarray
    asm: Assembled
    track: object = None
    s0: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.0))


def vector_field(t, y, args: RunArgs):
    """The pure vector field ``f(t, y, args)`` of a vehicle (``args = model.run_args(V)``).

    Drive it with any integrator: ``diffrax.ODETerm(vector_field)``, or
    ``scipy.integrate.solve_ivp(lambda t, y: np.asarray(jit_f(t, y, args)), ...)``."""
    if args.track is None:
        return args.model.rhs(args.asm, args.speed, y)
    trk = args.model.track_inputs(args.asm, args.track, args.speed, args.s0 + args.speed * t)
    return args.model.rhs(args.asm, args.speed, y, trk)


_JIT_FIELD = jax.jit(vector_field)


def jit_vector_field():
    """The jitted :func:`vector_field`, one for the process (compiled once per vehicle
    structure, whoever asks for it)."""
    return _JIT_FIELD
