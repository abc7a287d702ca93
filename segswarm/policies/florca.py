"""FL-ORCA: flocking preferred velocities made collision-free by ORCA.

The paper's scripted swarm, in two variants (``FLOrcaConfig.variant``); both hand
their preferred velocities to the same ORCA stage. See ``docs/policies.md`` for
the rules, every field and the measurements that chose the defaults.

``variant="paper"``: the paper's FL-ORCA as segswarm reads it (the paper gives
the rules in prose without constants; the weights below are the ones chosen
for it, see ``docs/paper-vs-segswarm.md``). For scripted
robot i of group k, with neighbours the nearest ``max_neighbors`` robots within
r2, ĝ the unit vector to the goal and u_j = p_j - p_i ("ahead within θ":
angle(u_j, ĝ) < θ):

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

``variant="segswarm"`` (default): groups that steer as one body and pass each
other on the right. With G_k the centroid of group k's scripted robots
(group-level information, a deliberate choice: a group's scripted robots share
their centroid, mean repulsion and one "veer" decision; learners take no part
unless ``learner_in_group="full"``, the view's ``group_member``),
ĥ_k the unit vector from G_k to the goal and e_ij = u_j / ‖u_j‖:

* group cohesion g = clip(o_i / ``cohesion_scale``, ``cohesion_max``), where
  o_i is G_k - p_i shortened by ``cohesion_slack``·sqrt(N_k) (no pull inside
  that radius, N_k the group's scripted robots); alignment a as above;
* repulsion q = clip(-Σ e_ij (1 - ‖u_j‖ / ``repulsion_radius``)) over other-group
  neighbours closer than ``repulsion_radius`` (all around, not only ahead), and
  its mean Q_k over the group's scripted robots (the whole group sidesteps what
  its members see);
* conflict flag: an other-group neighbour ahead within ``conflict_angle``,
  closer than ``conflict_radius``, whose velocity along ĝ is below
  ``conflict_speed``·w (it is not travelling with us). A group whose fraction f_k
  of members had the flag *at the previous step* turns its heading ĥ_k right by
  φ_k = ``veer_angle``·min(1, f_k / ``veer_full``): a consistent right-hand rule, so
  groups that meet at the centre pass each other right side to right side;
* direction = R(-φ_k) ĥ_k + ``group_cohesion``·g + ``alignment``·a
  + ``repulsion``·q + ``group_repulsion``·Q_k.
* on a map (``view.nav``) ĝ follows the route and each robot heads along its
  own ĝ (veered by φ_k) instead of ĥ_k; a neighbour whose ĝ is within
  ``same_way_angle`` of ours raises no conflict flag (it queues for the same
  passage); and g is dropped for a robot whose centroid is out of sight and
  whose route to the goal exceeds the centroid's by more than their straight
  distance plus ``detour_slack`` (its group is round a wall).

Either direction is clipped to norm 1, scaled to speed w, with arrival at the
goal, then ORCA (safety margin ``orca_margin``: 0.05 m for the paper variant,
0.1 m for segswarm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import ClassVar

import numpy as np

from segswarm._validate import check_choice, check_float
from segswarm.policies.base import (
    PolicyConfig,
    SwarmView,
    arrival_velocity,
    clip_norm,
    flock_neighbors,
    goal_directions,
    group_members,
    orca_step,
)
from segswarm.policies.florca_kernel import PARAMS, neighbour_terms, segswarm_preferred
from segswarm.policies.florca_paper import paper_preferred

VARIANTS = ("segswarm", "paper")
_NO_CONE = 2.0  # a cosine no pair of unit vectors exceeds: nobody is exempt
ORCA_MARGINS = {"segswarm": 0.1, "paper": 0.05}


@dataclass(frozen=True)
class FLOrcaConfig(PolicyConfig):
    """Every weight, radius and angle of FL-ORCA.

    The paper variant's defaults are the constants segswarm fixed for the paper's
    rules (``docs/paper-vs-segswarm.md``); the segswarm variant's were chosen by
    the swarm-quality report (``docs/policies.md``).

    Attributes:
        variant: ``"segswarm"`` (default: group steering with a right-hand rule)
            or ``"paper"`` (the paper's rules, bit for bit as first implemented).
        d_sep: Paper: separation radius from other-group robots ahead, m.
        d_ahead: Paper: radius of the ``other_ahead`` flag, m.
        d_view: Paper: radius of the ``free_view`` test, m; ``None`` uses r2.
        sep_angle: Paper: half-angle of the separation cone, degrees.
        ahead_angle: Paper: half-angle of the ``other_ahead`` cone, degrees.
        view_angle: Paper: half-angle of the ``free_view`` cone, degrees.
        sep_noise: Paper: separation is scaled by (1 + sep_noise * U(0, 1)).
        oa_free_c, oa_free_s, oa_free_a, oa_free_g: Paper: other ahead, free view.
        oa_follow_c, oa_follow_s, oa_follow_l: Paper: other ahead, follower.
        oa_right_c, oa_right_s, oa_right_a, oa_right_r: Paper: other ahead, turn
            right.
        oa_else_c, oa_else_s, oa_else_a: Paper: other ahead, otherwise.
        cl_right_g, cl_right_c, cl_right_a, cl_right_r: Paper: clear ahead, turn
            right.
        cl_follow_g, cl_follow_c, cl_follow_l: Paper: clear ahead, follower.
        cl_else_g, cl_else_c, cl_else_a: Paper: clear ahead, otherwise.
        group_cohesion: Segswarm: weight of the pull to the group centroid.
        cohesion_scale: Segswarm: centroid offset (m) at which the pull has norm 1.
        cohesion_max: Segswarm: cap on the pull's norm (stragglers far from the
            centroid are pulled harder than the heading, up to this).
        cohesion_slack: Segswarm: no pull within ``cohesion_slack`` * sqrt(N_k)
            m of the centroid (N_k scripted robots in the group: about the
            radius of a packed group), so a group's front is not held back.
        alignment: Segswarm: weight of the mean own-group neighbour velocity
            (m/s, clipped to norm 1).
        repulsion: Segswarm: weight of the push away from other-group neighbours.
        repulsion_radius: Segswarm: other-group neighbours closer than this push,
            linearly stronger when closer, m.
        group_repulsion: Segswarm: weight of the group's mean repulsion (every
            member sidesteps what any member sees).
        conflict_radius: Segswarm: range of the conflict flag, m.
        conflict_angle: Segswarm: half-angle (degrees) of the cone ahead (about
            ĝ) in which other-group neighbours can raise the conflict flag.
        conflict_speed: Segswarm: an other-group neighbour conflicts if its
            velocity along our ĝ is below ``conflict_speed`` * w (it is not
            travelling with us), in [-1, 1].
        veer_angle: Segswarm: how far a group in conflict turns its heading to
            the right, degrees in [0, 180] (0 disables the right-hand rule).
        veer_full: Segswarm: fraction of a group's members flagged at the
            previous step at which it turns by the full ``veer_angle``
            (proportionally less below it).
        same_way_angle: Segswarm, on maps: an other-group neighbour whose
            route direction is within this angle (degrees in [0, 180]; 0
            disables) of ours does not raise the conflict flag: it is heading
            for the same passage (queueing with us), not coming at us.
        detour_slack: Segswarm, on maps: a robot whose group centroid is out
            of sight and whose route to the goal is longer than the
            centroid's by more than their straight distance plus this (m) is
            not pulled to the centroid: its way to the group is a detour
            (round a wall), and the straight pull would pin it there.
        orca_tau: ORCA time horizon, s.
        orca_margin: Safety margin added to the robot radius in ORCA, m; ``None``
            uses the variant's: 0.05 (paper) or 0.1 (segswarm: no
            contacts over the paper grid with it; its faster groups touch a few
            times at 4 and 8 groups with 0.05-0.08).
        arrival_radius: Distance to the goal under which robots slow to a stop, m;
            ``None`` uses r1.
        speed_factor: Preferred speed as a fraction of w, in (0, 1] (ORCA may
            still use up to w to avoid a collision): a slower swarm.
    """

    variant: str = "segswarm"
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
    group_cohesion: float = 1.0
    cohesion_scale: float = 1.0
    cohesion_max: float = 2.0
    cohesion_slack: float = 0.15
    alignment: float = 0.5
    repulsion: float = 2.0
    repulsion_radius: float = 1.5
    group_repulsion: float = 1.0
    conflict_radius: float = 1.5
    conflict_angle: float = 90.0
    conflict_speed: float = 0.5
    veer_angle: float = 45.0
    veer_full: float = 0.05
    same_way_angle: float = 60.0
    detour_slack: float = 0.5
    orca_tau: float = 3.0
    orca_margin: float | None = None
    arrival_radius: float | None = None
    speed_factor: float = 1.0

    def __post_init__(self) -> None:
        """Validate: radii > 0, angles in (0, 180], weights >= 0.

        Values are stored as plain Python floats (numpy scalars are accepted).
        """
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "variant":
                v = check_choice(f.name, v, VARIANTS)
            elif f.name == "conflict_speed":
                v = check_float(f.name, v, -1.0, 1.0, low_open=False)
            elif f.name in ("veer_angle", "same_way_angle"):
                v = check_float(f.name, v, 0.0, 180.0, low_open=False)
            elif f.name in ("veer_full", "speed_factor"):
                v = check_float(f.name, v, 0.0, 1.0)
            elif f.name.endswith("_angle"):
                v = check_float(f.name, v, 0.0, 180.0)
            elif f.name in (
                "d_sep",
                "d_ahead",
                "orca_tau",
                "cohesion_scale",
                "cohesion_max",
                "repulsion_radius",
                "conflict_radius",
            ):
                v = check_float(f.name, v, 0.0, 1e3)
            elif f.name in ("d_view", "arrival_radius"):
                if v is not None:
                    v = check_float(f.name, v, 0.0, 1e3)
            elif f.name == "orca_margin":
                if v is not None:
                    v = check_float(f.name, v, 0.0, 1.0, low_open=False)
            else:
                v = check_float(f.name, v, 0.0, 1e3, low_open=False)
            object.__setattr__(self, f.name, v)

    @property
    def margin(self) -> float:
        """The ORCA safety margin in use (``orca_margin`` or the variant's)."""
        if self.orca_margin is not None:
            return self.orca_margin
        return ORCA_MARGINS[self.variant]


def _group_mean(
    values: np.ndarray, groups: np.ndarray, weights: np.ndarray, totals: np.ndarray
) -> np.ndarray:
    """(m, d) per-group weighted mean of (n, d) ``values`` (``totals`` > 0)."""
    m = totals.shape[0]
    sums = [
        np.bincount(groups, values[:, d] * weights, m) for d in range(values.shape[1])
    ]
    return np.stack(sums, axis=1) / totals[:, None]


@lru_cache(maxsize=64)
def _kernel_params(cfg: FLOrcaConfig, speed: float, r1: float) -> np.ndarray:
    """The compiled rule's constants (:data:`PARAMS` order), once per config."""
    values = {
        "repulsion_radius": cfg.repulsion_radius,
        "conflict_radius": cfg.conflict_radius,
        "cos_conflict": math.cos(math.radians(cfg.conflict_angle)),
        "conflict_speed": cfg.conflict_speed * speed,
        "cohesion_slack": cfg.cohesion_slack,
        "cohesion_scale": cfg.cohesion_scale,
        "cohesion_max": cfg.cohesion_max,
        "neg_veer": -math.radians(cfg.veer_angle),
        "veer_full": cfg.veer_full,
        "group_cohesion": cfg.group_cohesion,
        "alignment": cfg.alignment,
        "repulsion": cfg.repulsion,
        "group_repulsion": cfg.group_repulsion,
        "arrive": cfg.arrival_radius if cfg.arrival_radius is not None else r1,
    }
    out = np.array([values[name] for name in PARAMS], dtype=np.float64)
    out.setflags(write=False)
    return out


class FLOrcaPolicy:
    """The FL-ORCA scripted swarm (flocking + ORCA), synchronous flags."""

    name: ClassVar[str] = "fl-orca"
    config_cls: ClassVar[type[PolicyConfig]] = FLOrcaConfig

    def __init__(self, config: FLOrcaConfig | None = None) -> None:
        self.config = config or FLOrcaConfig()
        self.free_view = np.zeros(0, dtype=bool)
        self.follower = np.zeros(0, dtype=bool)
        self.conflict = np.zeros(0, dtype=bool)

    def reset(self, n_robots: int) -> None:
        """Clear last step's flags (nobody leads, follows or conflicts at t=0)."""
        self.free_view = np.zeros(n_robots, dtype=bool)
        self.follower = np.zeros(n_robots, dtype=bool)
        self.conflict = np.zeros(n_robots, dtype=bool)

    def reset_rows(self, rows: np.ndarray) -> None:
        """Clear the flags of robots ``rows`` only (one batched world restarts)."""
        for flags in (self.free_view, self.follower, self.conflict):
            flags[rows] = False

    def preferred(self, view: SwarmView) -> np.ndarray:
        """(n, 2) FL-ORCA preferred velocities; updates the flags for next step."""
        if self.config.variant == "paper":
            return self._paper(view)
        return self._segswarm(view)

    def _segswarm(self, view: SwarmView) -> np.ndarray:
        """Group steering with a right-hand rule; updates the conflict flags.

        In the open, one compiled call (:mod:`segswarm.policies.florca_kernel`,
        bit for bit :meth:`_segswarm_reference`); on a map, the reference.
        """
        n = view.positions.shape[0]
        if self.conflict.shape[0] != n:
            self.reset(n)
        if view.nav is not None:
            return self._segswarm_reference(view)
        cfg = self.config
        speed = np.broadcast_to(
            np.asarray(view.robot_speeds * cfg.speed_factor, dtype=np.float64), (n,)
        )
        pref, self.conflict = segswarm_preferred(
            view.positions,
            np.ascontiguousarray(view.velocities),
            view.groups,
            np.ascontiguousarray(view.goals, dtype=np.float64),
            np.ascontiguousarray(flock_neighbors(view)),
            group_members(view).astype(np.float64),
            self.conflict,
            np.ascontiguousarray(speed),
            _kernel_params(cfg, view.speed, view.r1),
        )
        return pref

    def _segswarm_reference(self, view: SwarmView) -> np.ndarray:
        """:meth:`_segswarm` in whole-array numpy (maps: routes and detours)."""
        cfg = self.config
        pos, grp = view.positions, view.groups
        n, m = pos.shape[0], view.goals.shape[0]
        if self.conflict.shape[0] != n:
            self.reset(n)
        ghat, gdist = goal_directions(view)
        # Per-robot sums over the k nearest (compiled: the O(n k) part).
        a_raw, q_raw, conflict = neighbour_terms(
            pos,
            np.ascontiguousarray(view.velocities),
            grp,
            flock_neighbors(view),
            ghat,
            cfg.repulsion_radius,
            cfg.conflict_radius,
            math.cos(math.radians(cfg.conflict_angle)),
            cfg.conflict_speed * view.speed,
            # On a map ĝ is the route's direction, so a robot whose route
            # runs our way queues with us (its slowness is the queue's, not a
            # head-on approach). In the open no neighbour is exempt.
            _NO_CONE
            if view.nav is None or cfg.same_way_angle == 0.0
            else math.cos(math.radians(cfg.same_way_angle)),
        )
        # Group-level quantities are shared among the group's members: by
        # default its scripted robots (a learner neither reports to its group
        # nor is waited for). A group without members (every robot a learner)
        # averages all of them.
        scripted = group_members(view).astype(np.float64)
        share = np.where((np.bincount(grp, scripted, m) > 0)[grp], scripted, 1.0)
        totals = np.maximum(np.bincount(grp, share, m), 1e-12)

        centroid = _group_mean(pos, grp, share, totals)
        off = centroid[grp] - pos
        if cfg.cohesion_slack > 0:
            dist = np.sqrt(off[:, 0] ** 2 + off[:, 1] ** 2)
            slack = cfg.cohesion_slack * np.sqrt(totals)[grp]
            off = (
                off * (np.maximum(dist - slack, 0.0) / np.maximum(dist, 1e-12))[:, None]
            )
        g = clip_norm(off / cfg.cohesion_scale, cfg.cohesion_max)
        if view.nav is not None:
            g = g * ~self._detoured(view, centroid, gdist)[:, None]
        a = clip_norm(a_raw)
        q = clip_norm(q_raw)
        q_group = _group_mean(q, grp, share, totals)
        # The group decides from last step's flags (synchronous, order-free).
        frac = np.bincount(grp, share * self.conflict, m) / totals
        phi = -math.radians(cfg.veer_angle) * np.minimum(1.0, frac / cfg.veer_full)
        cph, sph = np.cos(phi), np.sin(phi)
        if view.nav is None:
            to_goal = view.goals - centroid
            h = to_goal / np.maximum(np.linalg.norm(to_goal, axis=1), 1e-12)[:, None]
            heading = np.stack(
                [cph * h[:, 0] - sph * h[:, 1], sph * h[:, 0] + cph * h[:, 1]], axis=1
            )[grp]
        else:
            # Around obstacles each robot follows its own route (a member
            # behind a wall would be driven into it by its group's heading),
            # veered by its group's decision.
            c, s_ = cph[grp], sph[grp]
            heading = np.stack(
                [c * ghat[:, 0] - s_ * ghat[:, 1], s_ * ghat[:, 0] + c * ghat[:, 1]],
                axis=1,
            )
        direction = (
            heading
            + cfg.group_cohesion * g
            + cfg.alignment * a
            + cfg.repulsion * q
            + cfg.group_repulsion * q_group[grp]
        )
        self.conflict = conflict
        arrive = cfg.arrival_radius if cfg.arrival_radius is not None else view.r1
        return arrival_velocity(
            direction, ghat, gdist, view.robot_speeds * cfg.speed_factor, arrive
        )

    def _detoured(
        self, view: SwarmView, centroid: np.ndarray, gdist: np.ndarray
    ) -> np.ndarray:
        """(n,) bool: the robot's way to its group centroid is a detour.

        d is the route cost to the group's goal (the planning field, which
        weights cells near walls up: a test, not a bound on path length);
        when d(p_i) - d(G_k) exceeds the straight distance by
        ``detour_slack`` and G_k is out of sight, the straight pull to G_k
        points at an obstacle (a straggler behind a wall its group has passed), not at
        the group. A centroid in an obstacle or off the grid (d infinite)
        decides nothing.
        """
        nav = view.nav
        assert nav is not None
        pos, grp = view.positions, view.groups
        target = centroid[grp]
        d_c = nav.route_lengths(centroid, np.arange(centroid.shape[0]))[grp]
        straight = np.sqrt(
            (target[:, 0] - pos[:, 0]) ** 2 + (target[:, 1] - pos[:, 1]) ** 2
        )
        longer = np.isfinite(d_c) & (gdist - d_c > straight + self.config.detour_slack)
        if not longer.any():
            return longer
        return longer & ~nav.in_sight(pos, target)

    def _paper(self, view: SwarmView) -> np.ndarray:
        """The paper's rules (``variant="paper"``); updates last step's flags."""
        n = view.positions.shape[0]
        if self.free_view.shape[0] != n:
            self.reset(n)
        pref, self.free_view, self.follower = paper_preferred(
            view, self.config, self.free_view, self.follower
        )
        return pref

    def avoid(self, view: SwarmView, pref: np.ndarray) -> np.ndarray:
        """ORCA on the preferred velocities."""
        return orca_step(view, pref, self.config.orca_tau, self.config.margin)
