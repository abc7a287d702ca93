"""FL-ORCA: flocking preferred velocities made collision-free by ORCA.

The paper's scripted swarm. For scripted robot i of group k, with neighbours the
nearest ``max_neighbors`` robots within r2, ĝ the unit vector to the goal and
u_j = p_j - p_i ("ahead within θ": angle(u_j, ĝ) < θ):

* cohesion c = mean own-group neighbour offset; alignment a = mean own-group
  neighbour velocity; separation s = -Σ u_j over other-group neighbours ahead
  within ``sep_angle`` and closer than ``d_sep``, / (count + 1), times
  (1 + ``sep_noise``·U(0,1)). Each of c, a, s, ĝ clipped to norm <= 1.
* flags: ``other_ahead`` (other-group robot ahead within ``ahead_angle`` closer
  than ``d_ahead``); ``free_view`` (no robot ahead within ``view_angle`` closer
  than ``d_view``); ``follower`` (no free view and an own-group neighbour that had
  free view or was a follower at the previous step: follow the one closest to the
  goal, leader point L); ``turn_right`` (no free view, not a follower, and an
  other-group neighbour: head along ĝ rotated by -90°). Neighbours' flags are
  read from the previous control step (synchronous, order-independent).
* preferred direction, by case (weights are config fields)::

      other ahead, free view   15c + 0.5s + 5a + 0.35ĝ
      other ahead, follower    15c + 0.5s + 50(L - p)
      other ahead, turn right  50c + 0.5s + a + 15ĝ⊥
      other ahead, otherwise   50c + 0.5s + 5a
      clear, turn right        ĝ + 15c + 2a + 50ĝ⊥
      clear, follower          ĝ + 10c + 50(L - p)
      clear, otherwise         ĝ + c + a

  clipped to norm 1, scaled to speed w, with arrival at the goal, then ORCA.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from segswarm.config import check_float
from segswarm.policies.base import (
    PolicyConfig,
    SwarmView,
    arrival_velocity,
    clip_norm,
    goal_directions,
)
from segswarm.policies.goal import orca_step


@dataclass(frozen=True)
class FLOrcaConfig(PolicyConfig):
    """Every weight, radius and angle of FL-ORCA (defaults: SPEC §4).

    Attributes:
        d_sep: Separation radius from other-group robots ahead, m.
        d_ahead: Radius of the ``other_ahead`` flag, m.
        d_view: Radius of the ``free_view`` test, m; ``None`` uses r2.
        sep_angle: Half-angle of the separation cone, degrees.
        ahead_angle: Half-angle of the ``other_ahead`` cone, degrees.
        view_angle: Half-angle of the ``free_view`` cone, degrees.
        sep_noise: Separation is scaled by (1 + sep_noise * U(0, 1)).
        oa_free_c, oa_free_s, oa_free_a, oa_free_g: Other ahead, free view.
        oa_follow_c, oa_follow_s, oa_follow_l: Other ahead, follower.
        oa_right_c, oa_right_s, oa_right_a, oa_right_r: Other ahead, turn right.
        oa_else_c, oa_else_s, oa_else_a: Other ahead, otherwise.
        cl_right_g, cl_right_c, cl_right_a, cl_right_r: Clear ahead, turn right.
        cl_follow_g, cl_follow_c, cl_follow_l: Clear ahead, follower.
        cl_else_g, cl_else_c, cl_else_a: Clear ahead, otherwise.
        orca_tau: ORCA time horizon, s.
        orca_margin: Safety margin added to the robot radius in ORCA, m.
        arrival_radius: Distance to the goal under which robots slow to a stop, m;
            ``None`` uses r1.
    """

    d_sep: float = 0.4
    d_ahead: float = 0.8
    d_view: float | None = None
    sep_angle: float = 45.0
    ahead_angle: float = 90.0
    view_angle: float = 20.0
    sep_noise: float = 0.2
    oa_free_c: float = 15.0
    oa_free_s: float = 0.5
    oa_free_a: float = 5.0
    oa_free_g: float = 0.35
    oa_follow_c: float = 15.0
    oa_follow_s: float = 0.5
    oa_follow_l: float = 50.0
    oa_right_c: float = 50.0
    oa_right_s: float = 0.5
    oa_right_a: float = 1.0
    oa_right_r: float = 15.0
    oa_else_c: float = 50.0
    oa_else_s: float = 0.5
    oa_else_a: float = 5.0
    cl_right_g: float = 1.0
    cl_right_c: float = 15.0
    cl_right_a: float = 2.0
    cl_right_r: float = 50.0
    cl_follow_g: float = 1.0
    cl_follow_c: float = 10.0
    cl_follow_l: float = 50.0
    cl_else_g: float = 1.0
    cl_else_c: float = 1.0
    cl_else_a: float = 1.0
    orca_tau: float = 3.0
    orca_margin: float = 0.05
    arrival_radius: float | None = None
    variant: str = "segswarm"
    coh_w: float = 2.0
    coh_scale: float = 1.0
    loc_coh_w: float = 0.0
    align_w: float = 0.5
    rep_w: float = 1.0
    d_repel: float = 1.0
    grep_w: float = 1.0
    d_conflict: float = 1.5
    conflict_angle: float = 90.0
    conflict_cos: float = 0.5
    veer_deg: float = 60.0
    veer_full: float = 0.2

    def __post_init__(self) -> None:
        """Validate: radii > 0, angles in (0, 180], weights >= 0."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "variant":
                continue
            if f.name == "conflict_cos":
                check_float(f.name, v, -1.0, 1.0, low_open=False)
            elif f.name.endswith("_angle"):
                check_float(f.name, v, 0.0, 180.0)
            elif f.name in ("d_sep", "d_ahead", "orca_tau"):
                check_float(f.name, v, 0.0, 1e3)
            elif f.name in ("d_view", "arrival_radius"):
                if v is not None:
                    check_float(f.name, v, 0.0, 1e3)
            else:
                check_float(f.name, v, 0.0, 1e3, low_open=False)


class FLOrcaPolicy:
    """The FL-ORCA scripted swarm (flocking + ORCA), synchronous flags."""

    name: ClassVar[str] = "fl-orca"
    config_cls: ClassVar[type[PolicyConfig]] = FLOrcaConfig

    def __init__(self, config: FLOrcaConfig | None = None) -> None:
        self.config = config or FLOrcaConfig()
        self.free_view = np.zeros(0, dtype=bool)
        self.follower = np.zeros(0, dtype=bool)

    def reset(self, n_robots: int) -> None:
        """Clear last step's flags (nobody is a leader or follower at t=0)."""
        self.free_view = np.zeros(n_robots, dtype=bool)
        self.follower = np.zeros(n_robots, dtype=bool)

    def preferred(self, view: SwarmView) -> np.ndarray:
        """(n, 2) FL-ORCA preferred velocities; updates the flags for next step."""
        if self.config.variant == "paper":
            return self._paper(view)
        return self._segswarm(view)

    def _segswarm(self, view: SwarmView) -> np.ndarray:
        cfg = self.config
        n = view.positions.shape[0]
        pos = view.positions
        grp = view.groups
        m = view.goals.shape[0]
        knn = view.neighbors.knn
        valid = knn >= 0
        nb = np.maximum(knn, 0)
        ghat, gdist = goal_directions(view)
        u = pos[nb] - pos[:, None, :]
        ud = np.sqrt(u[..., 0] ** 2 + u[..., 1] ** 2)
        unit = u / np.maximum(ud, 1e-12)[..., None]
        cos = unit[..., 0] * ghat[:, None, 0] + unit[..., 1] * ghat[:, None, 1]
        own = valid & (grp[nb] == grp[:, None])
        other = valid & ~own
        cnt = np.maximum(np.bincount(grp, minlength=m), 1)
        cen = np.stack(
            [np.bincount(grp, pos[:, 0], m), np.bincount(grp, pos[:, 1], m)], 1
        ) / cnt[:, None]
        cg = clip_norm((cen[grp] - pos) / cfg.coh_scale)
        n_own = own.sum(axis=1)
        c = clip_norm((u * own[..., None]).sum(1) / np.maximum(n_own, 1)[:, None])
        a = clip_norm(
            (view.velocities[nb] * own[..., None]).sum(1)
            / np.maximum(n_own, 1)[:, None]
        )
        wrep = other & (ud < cfg.d_repel)
        rep = -(unit * (wrep * (1.0 - ud / cfg.d_repel))[..., None]).sum(1)
        rep = clip_norm(rep)
        vj = view.velocities[nb]
        vdot = vj[..., 0] * ghat[:, None, 0] + vj[..., 1] * ghat[:, None, 1]
        conf = (
            other
            & (ud < cfg.d_conflict)
            & (cos > math.cos(math.radians(cfg.conflict_angle)))
            & (vdot < cfg.conflict_cos * view.speed)
        ).any(1)
        lev = np.bincount(grp, conf.astype(float), m) / cnt
        grep = np.stack(
            [np.bincount(grp, rep[:, 0], m), np.bincount(grp, rep[:, 1], m)], 1
        ) / cnt[:, None]
        gg = view.goals - cen
        gg = gg / np.maximum(np.linalg.norm(gg, axis=1), 1e-12)[:, None]
        phi = -math.radians(cfg.veer_deg) * np.minimum(1.0, lev / cfg.veer_full)
        cph, sph = np.cos(phi), np.sin(phi)
        head = np.stack(
            [cph * gg[:, 0] - sph * gg[:, 1], sph * gg[:, 0] + cph * gg[:, 1]], 1
        )
        direction = (
            head[grp]
            + cfg.coh_w * cg
            + cfg.loc_coh_w * c
            + cfg.align_w * a
            + cfg.rep_w * rep
            + cfg.grep_w * grep[grp]
        )
        arrive = cfg.arrival_radius if cfg.arrival_radius is not None else view.r1
        return arrival_velocity(direction, ghat, gdist, view.speed, arrive)

    def _paper(self, view: SwarmView) -> np.ndarray:
        cfg = self.config
        n = view.positions.shape[0]
        if self.free_view.shape[0] != n:
            self.reset(n)
        knn = view.neighbors.knn
        valid = knn >= 0
        nb = np.maximum(knn, 0)
        ghat, gdist = goal_directions(view)
        u = view.positions[nb] - view.positions[:, None, :]
        ud = np.sqrt(u[..., 0] ** 2 + u[..., 1] ** 2)
        cos = (u[..., 0] * ghat[:, None, 0] + u[..., 1] * ghat[:, None, 1]) / (
            np.maximum(ud, 1e-12)
        )
        own = valid & (view.groups[nb] == view.groups[:, None])
        other = valid & ~own
        n_own = own.sum(axis=1)

        def ahead(deg: float) -> np.ndarray:
            return cos > math.cos(math.radians(deg))

        c = clip_norm((u * own[..., None]).sum(1) / np.maximum(n_own, 1)[:, None])
        a = clip_norm(
            (view.velocities[nb] * own[..., None]).sum(1)
            / np.maximum(n_own, 1)[:, None]
        )
        sep = other & ahead(cfg.sep_angle) & (ud < cfg.d_sep)
        s = -(u * sep[..., None]).sum(1) / (sep.sum(1) + 1)[:, None]
        noise = 1.0 + cfg.sep_noise * view.rng.uniform(size=n)
        s = clip_norm(s * np.asarray(noise)[:, None])
        g = clip_norm(ghat)
        gperp = np.stack([g[:, 1], -g[:, 0]], axis=1)

        other_ahead = (other & ahead(cfg.ahead_angle) & (ud < cfg.d_ahead)).any(1)
        d_view = cfg.d_view if cfg.d_view is not None else view.r2
        free_view = ~(valid & ahead(cfg.view_angle) & (ud < d_view)).any(1)
        # Followable mates: own-group neighbours that led or followed last step.
        lead_ok = own & (self.free_view[nb] | self.follower[nb])
        follower = ~free_view & lead_ok.any(1)
        mate_goal_dist = np.where(
            lead_ok,
            np.linalg.norm(
                view.positions[nb] - view.goals[view.groups][:, None], axis=-1
            ),
            np.inf,
        )
        leader = nb[np.arange(n), np.argmin(mate_goal_dist, axis=1)]
        to_leader = view.positions[leader] - view.positions
        other_near = other.any(1)
        turn_right = ~free_view & ~follower & other_near

        def mix(*terms: tuple[float, np.ndarray]) -> np.ndarray:
            out = np.zeros((n, 2))
            for w, t in terms:
                if w:
                    out = out + w * t
            return out

        k = cfg
        cases = [
            (
                other_ahead & free_view,
                mix(
                    (k.oa_free_c, c),
                    (k.oa_free_s, s),
                    (k.oa_free_a, a),
                    (k.oa_free_g, g),
                ),
            ),
            (
                other_ahead & follower,
                mix((k.oa_follow_c, c), (k.oa_follow_s, s), (k.oa_follow_l, to_leader)),
            ),
            (
                other_ahead & turn_right,
                mix(
                    (k.oa_right_c, c),
                    (k.oa_right_s, s),
                    (k.oa_right_a, a),
                    (k.oa_right_r, gperp),
                ),
            ),
            (other_ahead, mix((k.oa_else_c, c), (k.oa_else_s, s), (k.oa_else_a, a))),
            (
                turn_right,
                mix(
                    (k.cl_right_g, g),
                    (k.cl_right_c, c),
                    (k.cl_right_a, a),
                    (k.cl_right_r, gperp),
                ),
            ),
            (
                follower,
                mix((k.cl_follow_g, g), (k.cl_follow_c, c), (k.cl_follow_l, to_leader)),
            ),
            (
                np.ones(n, dtype=bool),
                mix((k.cl_else_g, g), (k.cl_else_c, c), (k.cl_else_a, a)),
            ),
        ]
        conds = [cond for cond, _ in cases]
        choices = [val for _, val in cases]
        idx = np.argmax(np.stack(conds, axis=0), axis=0)
        direction = np.stack(choices, axis=0)[idx, np.arange(n)]
        self.free_view, self.follower = free_view, follower
        arrive = cfg.arrival_radius if cfg.arrival_radius is not None else view.r1
        return arrival_velocity(direction, ghat, gdist, view.speed, arrive)

    def avoid(self, view: SwarmView, pref: np.ndarray) -> np.ndarray:
        """ORCA on the preferred velocities."""
        return orca_step(view, pref, self.config.orca_tau, self.config.orca_margin)

    def act(self, view: SwarmView) -> np.ndarray:
        """(n, 2) collision-free velocities: FL-ORCA preferences through ORCA."""
        return self.avoid(view, self.preferred(view))
