"""Draw the world at time ``t`` from a run's records: the one picture of a run.

``draw_frame(records, t)`` returns an RGB image (``uint8``, height x width x 3): the map
to scale on the left (north up), a side panel with the clock, the counters and the
legend on the right.  The video writer uses it for every frame and the environments'
``rgb_array`` render uses it on a live world's records; the HTML page draws the same
symbols from the same style table (:mod:`ecosim.replay.style`).

What is drawn at ``t``: the trajectory sample in force (the last one at or before ``t``:
positions are not interpolated); towers coloured by the inspections recorded up to
``t``; storm shading between ``storm_start`` and ``storm_end``; each strike as a flash
at its position for ``strike_flash`` seconds after it lands; each EMF fault at its
position from ``emf_fault`` until it is reported or ends; attacks and deaths briefly.

Speed: the static world (wires, towers' places, legend) is drawn once per background
(day, night, storm); a frame copies one and adds the bodies with OpenCV primitives.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ecosim.replay.data import RunRecords
from ecosim.replay.style import FRAME, STYLE, swarm_colour

__all__ = ["Drawer", "Viewport", "draw_frame"]

_FONT = cv2.FONT_HERSHEY_SIMPLEX
_AA = cv2.LINE_AA
ACTION_NAMES = {
    1: "recharge", 2: "shut down", 3: "search", 4: "search rapid", 5: "hide",
    6: "undesirable", 7: "flee", 8: "shelter", 9: "inspect tower", 10: "report EMF",
    11: "mount tower", 12: "dismount tower",
}


class Viewport:
    """World metres to frame pixels: the world fitted in the map square, north up."""

    def __init__(self, width: float, height: float, size: int = FRAME["map"],
                 margin: int = FRAME["margin"]) -> None:
        self.width, self.height = float(width), float(height)
        self.margin = margin
        self.scale = (size - 2 * margin) / max(self.width, self.height)

    def px(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Pixel column and row (rounded) of world points."""
        c = np.rint(self.margin + np.asarray(x, float) * self.scale).astype(np.int64)
        r = np.rint(self.margin + (self.height - np.asarray(y, float)) * self.scale)
        r = r.astype(np.int64)
        return c, r

    def length(self, metres: float) -> int:
        return max(1, round(metres * self.scale))


def _bgr(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    return int(rgb[0]), int(rgb[1]), int(rgb[2])  # frames are RGB throughout; OpenCV does not care


def _symbol(img: np.ndarray, c: int, r: int, support: int, colour, filled: bool = True) -> None:
    """A bot's symbol: disk on the ground, triangle on a tower, diamond on a wire."""
    rad = STYLE["bot_radius"]
    th = -1 if filled else 1
    if support == 2:  # wire: diamond
        pts = np.array([[c, r - rad - 1], [c + rad + 1, r], [c, r + rad + 1], [c - rad - 1, r]],
                       np.int32)
        (cv2.fillConvexPoly(img, pts, colour, _AA) if filled
         else cv2.polylines(img, [pts], True, colour, 1, _AA))
    elif support == 1:  # tower: triangle
        pts = np.array([[c, r - rad - 1], [c + rad + 1, r + rad], [c - rad - 1, r + rad]], np.int32)
        (cv2.fillConvexPoly(img, pts, colour, _AA) if filled
         else cv2.polylines(img, [pts], True, colour, 1, _AA))
    else:
        cv2.circle(img, (c, r), rad, colour, th, _AA)


def _leader(img: np.ndarray, c: int, r: int) -> None:
    """The legend's leader: a ground bot with the leader's ring."""
    _symbol(img, c, r, 0, swarm_colour(0))
    cv2.circle(img, (c, r), 7, STYLE["leader_ring"], 1, _AA)


class Drawer:
    """Draws frames of one run; keeps the backgrounds and the event indexes.

    Args:
        records: the run's records.
    """

    def __init__(self, records: RunRecords) -> None:
        self.rec = records
        w = records.world
        self.view = Viewport(w.width, w.height)
        self.size = (FRAME["height"], FRAME["width"])
        self._index_events()
        self.backgrounds = {k: self._background(STYLE[k]) for k in
                            ("background", "night_background", "storm_background")}

    # -- precomputation ---------------------------------------------------------------
    def _index_events(self) -> None:
        r = self.rec
        end = max(r.end, float(r.ev_t.max()) if len(r.ev_t) else 0.0) + 1.0
        st = r.ev_t[r.events_of("storm_start")]
        en = r.ev_t[r.events_of("storm_end")]
        self.storms = [(float(s), float(en[en >= s].min()) if (en >= s).any() else end)
                       for s in st]
        self.strikes = r.events_of("strike")
        self.attacks = r.events_of("attack")
        self.deaths = r.events_of("death")
        self.faults: list[tuple[float, float, float, float]] = []  # start, end, x, y
        f_open = r.events_of("emf_fault")
        closing = np.concatenate([r.events_of("emf_reported"), r.events_of("emf_end")])
        fid = r.ev["fault"]
        for i in f_open.tolist():
            close = closing[fid[closing] == fid[i]]
            stop = float(r.ev_t[close].min()) if len(close) else end
            self.faults.append((float(r.ev_t[i]), stop, float(r.ev_x[i]), float(r.ev_y[i])))
        insp = r.events_of("inspection")
        n_t = len(r.world.tx)
        self.inspections = [np.sort(r.ev_t[insp[r.ev["tower"][insp] == j]]) for j in range(n_t)]
        self.known_inspections = r.has_events and len(insp) > 0
        self.inspected_in_run = np.sort(r.ev_t[insp[r.ev["swarm"][insp] >= 0]])
        ep = r.events_of("episode_end")
        self.ep_t = r.ev_t[ep]
        self.ep_reward = np.cumsum(np.nan_to_num(r.ev["reward"][ep]))
        self.ep_steps = np.cumsum(np.maximum(r.ev["steps"][ep], 0))
        self.strike_t = r.ev_t[self.strikes]
        self.death_t = r.ev_t[self.deaths]
        self.attack_t = r.ev_t[self.attacks]

    def _background(self, colour) -> np.ndarray:
        h, w = self.size
        img = np.empty((h, w, 3), np.uint8)
        img[:] = STYLE["panel"]
        m = FRAME["map"]
        img[:, :m] = colour
        v, world = self.view, self.rec.world
        c0, r0 = v.px(0, world.height)
        c1, r1 = v.px(world.width, 0)
        cv2.rectangle(img, (int(c0), int(r0)), (int(c1), int(r1)), (150, 150, 150), 1)
        cs, rs = v.px(world.tx, world.ty)
        for li in np.unique(world.tline).tolist():
            k = np.flatnonzero(world.tline == li)
            pts = np.column_stack([cs[k], rs[k]]).astype(np.int32)
            cv2.polylines(img, [pts], False, STYLE["wire"], STYLE["wire_width"], _AA)
        cv2.line(img, (m, 0), (m, h), (180, 180, 180), 1)
        self._legend(img)
        return img

    def _legend(self, img: np.ndarray) -> None:
        x0, y = FRAME["map"] + 14, 270
        rows = [
            ("ground bot (swarm colour)", lambda c, r: _symbol(img, c, r, 0, swarm_colour(0))),
            ("on a tower", lambda c, r: _symbol(img, c, r, 1, swarm_colour(1))),
            ("on a wire", lambda c, r: _symbol(img, c, r, 2, swarm_colour(2))),
            ("leader", lambda c, r: _leader(img, c, r)),
            ("lone bot", lambda c, r: _symbol(img, c, r, 0, STYLE["lone"], filled=False)),
            ("shut down (dormant)", lambda c, r: self._dormant(img, c, r)),
            ("adversary", lambda c, r: cv2.circle(img, (c, r), STYLE["adversary_radius"],
                                                  STYLE["adversary"]["fox"], -1, _AA)),
            ("tower ok / due / overdue", lambda c, r: [
                cv2.rectangle(img, (c - 4 + 12 * k, r - 4), (c + 4 + 12 * k, r + 4), col, -1)
                for k, col in enumerate((STYLE["tower_ok"], STYLE["tower_due"],
                                         STYLE["tower_overdue"]))]),
            ("lightning strike", lambda c, r: cv2.circle(img, (c, r), 6, STYLE["strike"], -1, _AA)),
            ("EMF fault (unreported)", lambda c, r: self._emf(img, c, r)),
            ("attack", lambda c, r: self._cross(img, c, r, STYLE["attack"], 5)),
            ("sensor range", lambda c, r: cv2.circle(img, (c, r), 7, STYLE["sensor"], 1, _AA)),
        ]
        cv2.putText(img, "legend", (x0, y - 18), _FONT, 0.45, STYLE["text"], 1, _AA)
        for label, draw in rows:
            draw(x0 + 8, y)
            cv2.putText(img, label, (x0 + 44, y + 4), _FONT, 0.4, STYLE["text"], 1, _AA)
            y += 22

    @staticmethod
    def _cross(img, c, r, colour, s) -> None:
        cv2.line(img, (c - s, r - s), (c + s, r + s), colour, 2, _AA)
        cv2.line(img, (c - s, r + s), (c + s, r - s), colour, 2, _AA)

    def _dormant(self, img, c, r) -> None:
        cv2.circle(img, (c, r), STYLE["bot_radius"], STYLE["dormant"], 1, _AA)
        self._cross(img, c, r, STYLE["dormant"], 3)

    @staticmethod
    def _emf(img, c, r) -> None:
        cv2.circle(img, (c, r), 7, STYLE["emf"], 2, _AA)
        cv2.putText(img, "E", (c - 4, r + 4), _FONT, 0.35, STYLE["emf"], 1, _AA)

    # -- one frame --------------------------------------------------------------------
    def in_storm(self, t: float) -> bool:
        return any(s <= t < e for s, e in self.storms)

    def tower_status(self, t: float) -> np.ndarray:
        """0 ok, 1 due, 2 overdue, per tower, from the inspections recorded up to ``t``."""
        w = self.rec.world
        out = np.zeros(len(w.tx), np.int8)
        if not self.known_inspections:
            return out
        for j, times in enumerate(self.inspections):
            k = np.searchsorted(times, t, side="right")
            last = times[k - 1] if k else -np.inf
            wait = t - last
            if wait >= w.inspection_interval * (1 + STYLE["overdue_after"]):
                out[j] = 2
            elif wait >= w.inspection_interval:
                out[j] = 1
        return out

    def draw(self, t: float) -> np.ndarray:
        """The frame at time ``t`` (RGB, ``uint8``)."""
        rec, v, st = self.rec, self.view, STYLE
        storm = self.in_storm(t)
        night = float(rec.world.daylight(t)) < 0.05
        img = self.backgrounds["storm_background" if storm else
                               "night_background" if night else "background"].copy()
        w = rec.world
        # towers by inspection
        status = self.tower_status(t)
        cs, rs = v.px(w.tx, w.ty)
        s = st["tower_size"]
        cols = (st["tower_ok"], st["tower_due"], st["tower_overdue"])
        for c, r, k in zip(cs.tolist(), rs.tolist(), status.tolist()):
            cv2.rectangle(img, (c - s, r - s), (c + s, r + s), cols[k], -1)
        # hazards
        for t0, t1, x, y in self.faults:
            if t0 <= t < t1:
                c, r = v.px(x, y)
                self._emf(img, int(c), int(r))
        self._flashes(img, t)
        # bodies of the sample in force
        sl = rec.rows_at(t)
        kind = rec.kind[sl]
        cs, rs = v.px(rec.x[sl], rec.y[sl])
        adv = np.flatnonzero(kind > 0)
        for i in adv.tolist():
            name = w.adversary_kinds[kind[i] - 1] if kind[i] - 1 < len(w.adversary_kinds) else ""
            colour = st["adversary"].get(name, st["adversary_other"])
            rad = v.length(w.adversary_sensor.get(name, 0.0))
            cv2.circle(img, (int(cs[i]), int(rs[i])), rad, st["adversary_sensor"], 1, _AA)
            cv2.circle(img, (int(cs[i]), int(rs[i])), st["adversary_radius"], colour, -1, _AA)
        bots = np.flatnonzero(kind == 0)
        labels = len(bots) <= st["max_labels"]
        self._bots(img, sl.start, bots, cs, rs, labels)
        self._panel(img, t, sl, bots, storm, night)
        return img

    def _flashes(self, img: np.ndarray, t: float) -> None:
        rec, v, st = self.rec, self.view, STYLE
        lo = np.searchsorted(self.strike_t, t - st["strike_flash"], side="right")
        hi = np.searchsorted(self.strike_t, t, side="right")
        rad = v.length(rec.world.danger_radius)
        for i in self.strikes[lo:hi].tolist():
            c, r = (int(q) for q in v.px(rec.ev_x[i], rec.ev_y[i]))
            cv2.circle(img, (c, r), rad, st["strike"], 2, _AA)
            cv2.circle(img, (c, r), 9, st["strike"], -1, _AA)
            cv2.circle(img, (c, r), 4, st["strike_core"], -1, _AA)
        lo = np.searchsorted(self.attack_t, t - st["attack_flash"], side="right")
        hi = np.searchsorted(self.attack_t, t, side="right")
        for i in self.attacks[lo:hi].tolist():
            c, r = (int(q) for q in v.px(rec.ev_x[i], rec.ev_y[i]))
            cv2.circle(img, (c, r), 10, st["attack"], 1, _AA)
        lo = np.searchsorted(self.death_t, t - st["death_flash"], side="right")
        hi = np.searchsorted(self.death_t, t, side="right")
        for i in self.deaths[lo:hi].tolist():
            if np.isfinite(rec.ev_x[i]):
                c, r = (int(q) for q in v.px(rec.ev_x[i], rec.ev_y[i]))
                self._cross(img, c, r, st["death"], 4)

    def _bots(self, img, base, bots, cs, rs, labels) -> None:
        rec, st, v = self.rec, STYLE, self.view
        idx = base + bots
        sw, sup = rec.swarm[idx], rec.support[idx]
        lead, dorm, charge = rec.leader[idx], rec.dormant[idx], rec.charge[idx]
        members = np.flatnonzero(sw >= 0)
        # swarms: sensor range around the centre, average charge beside the cluster
        if len(members):
            ids, inv = np.unique(sw[members], return_inverse=True)
            n = np.bincount(inv)
            cx = np.bincount(inv, cs[bots][members]) / n
            cy = np.bincount(inv, rs[bots][members]) / n
            right = np.full(len(ids), -1.0)
            np.maximum.at(right, inv, cs[bots][members].astype(float))
            mean_q = np.bincount(inv, np.nan_to_num(charge[members])) / n
            rad = v.length(rec.world.sensor_range)
            for k in range(len(ids)):
                cv2.circle(img, (int(cx[k]), int(cy[k])), rad, st["sensor"], 1, _AA)
                if labels:
                    cv2.putText(img, f"{mean_q[k]:.2f}", (int(right[k]) + 7, int(cy[k]) + 4),
                                _FONT, 0.33, swarm_colour(ids[k]), 1, _AA)
        for j, i in enumerate(bots.tolist()):
            c, r = int(cs[i]), int(rs[i])
            if dorm[j]:
                self._dormant(img, c, r)
            elif sw[j] < 0:
                _symbol(img, c, r, int(sup[j]), st["lone"], filled=False)
                if labels and np.isfinite(charge[j]):
                    cv2.putText(img, f"{charge[j]:.2f}", (c + 6, r - 4), _FONT, 0.3,
                                st["lone"], 1, _AA)
            else:
                _symbol(img, c, r, int(sup[j]), swarm_colour(sw[j]))
                if lead[j]:
                    cv2.circle(img, (c, r), 7, st["leader_ring"], 1, _AA)

    def _panel(self, img, t, sl, bots, storm, night) -> None:
        rec, st = self.rec, STYLE
        x0, y = FRAME["map"] + 14, 28
        idx = sl.start + bots
        sw = rec.swarm[idx]
        n_sw = len(np.unique(sw[sw >= 0]))
        k = np.searchsorted(self.ep_t, t, side="right")
        reward = float(self.ep_reward[k - 1]) if k else 0.0
        steps = int(self.ep_steps[k - 1]) if k else 0
        strikes = int(np.searchsorted(self.strike_t, t, side="right"))
        insp = int(np.searchsorted(self.inspected_in_run, t, side="right"))
        lost = int(np.searchsorted(self.death_t, t, side="right"))
        if rec.counters is not None:  # a live world: its own counts
            strikes, insp, lost = (rec.counters[k] for k in ("strikes", "inspections", "lost"))
        w = rec.world
        lines = [
            (f"t = {t:7.1f} s" + (f" / {w.duration:g} s" if w.duration else ""), 0.6),
            (f"{w.name} seed {w.seed} {w.method}".strip(), 0.4),
            ("storm" if storm else ("night" if night else "day"), 0.45),
            (f"swarms {n_sw}   bots alive {len(bots)}", 0.45),
            (f"lone {int((sw < 0).sum())}   shut down {int(rec.dormant[idx].sum())}", 0.45),
            ((f"reward so far {reward:.1f}" + (f" ({reward / steps:.3f}/step)" if steps else ""))
             if len(self.ep_t) or rec.counters is None else "reward so far n/a", 0.45),
            (f"strikes {strikes}  inspections {insp}  lost {lost}", 0.4),
        ]
        if rec.status not in ("complete", "live"):
            lines.append((f"run {rec.status}", 0.45))
        for text, scale in lines:
            cv2.putText(img, text, (x0, y), _FONT, scale, st["text"], 1, _AA)
            y += int(26 * max(scale, 0.45) / 0.45) if scale > 0.45 else 22


def draw_frame(records: RunRecords, t: float) -> np.ndarray:
    """The world at time ``t`` as an RGB image (the drawer is kept on ``records``)."""
    drawer = records.__dict__.get("_drawer")
    if drawer is None:
        drawer = records.__dict__["_drawer"] = Drawer(records)
    return drawer.draw(float(t))


def frame_times(start: float, stop: float, fps: float, speed: float) -> np.ndarray:
    """Simulated times of the frames of a video from ``start`` to ``stop``."""
    step = speed / fps
    n = math.floor((stop - start) / step + 1e-9) + 1
    return start + step * np.arange(max(n, 1))
