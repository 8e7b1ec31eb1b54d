"""Which detected person is the performer: tracking within a camera, choice across cameras.

The rule (documented in :func:`fvvgraph.io.keypoints.read_openpose_views`):

1. **Track** people frame to frame in each camera: Hungarian assignment on the mean keypoint
   distance divided by the person's bounding-box diagonal; a match costing more than
   :data:`GATE` (half a body size) starts a new track; a track survives :data:`MAX_GAP` frames
   without a detection. A leftover partial skeleton that fits the same track on the joints the
   matched one lacks (OpenPose split one body in two) is merged into it.
2. **Score** each track: median bounding-box diagonal (px) x frames present x mean keypoint
   confidence. Without calibration the best-scoring track of each camera is the performer.
3. With a calibration, the choice is made **across cameras**: each camera starts from its
   best-scoring track, then, in turns until nothing changes, takes the track whose keypoints lie
   closest to the epipolar lines of the other cameras' choices (median symmetric epipolar
   distance, px, over at least :data:`MIN_COMMON` shared joint observations; the median over the
   other cameras). A bystander seen by one camera cannot agree with the others' performer.
4. **Chain**: tracks that never overlap the chosen one in time and start (or end) within
   :data:`LINK_GATE` body sizes of it are appended, so a performer lost for a while and found again
   stays one person.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fvvgraph.cameras import Camera

__all__: list[str] = []  # private helpers of fvvgraph.io.keypoints

#: Largest matching cost (mean keypoint distance / body size) of one person in consecutive frames.
GATE = 0.5
#: Frames a track may go undetected and still be continued.
MAX_GAP = 5
#: Largest cost to join a later (or earlier) track to the chosen one across a gap.
LINK_GATE = 1.0
#: Joints two partial skeletons of one split body may both have (rule 1).
SPLIT_OVERLAP = 2
#: Shared joint observations two tracks of different cameras need to be compared.
MIN_COMMON = 10


@dataclass
class Track:
    """One person followed through a camera's frames."""

    frames: list[int] = field(default_factory=list)  # indices into the camera's frame list
    people: list[np.ndarray] = field(default_factory=list)  # (J, 3) x, y, confidence each

    def points(self, n_frames: int, n_joints: int) -> np.ndarray:
        """``(n_frames, J, 3)``: this track's keypoints, confidence 0 where absent."""
        out = np.zeros((n_frames, n_joints, 3))
        if self.frames:
            out[self.frames] = np.stack(self.people)
        return out

    @property
    def score(self) -> float:
        """Median body size (px) x frames present x mean confidence."""
        sizes = [_size(p) for p in self.people]
        conf = float(np.mean([p[:, 2].mean() for p in self.people]))
        return float(np.median(sizes)) * len(self.people) * conf


def _size(person: np.ndarray) -> float:
    """Bounding-box diagonal (px) of a person's detected keypoints (0 when none)."""
    ok = person[:, 2] > 0
    if not ok.any():
        return 0.0
    xy = person[ok, :2]
    return float(np.hypot(*(xy.max(axis=0) - xy.min(axis=0))))


def _cost(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance of the joints both people have, over the larger body size; inf if < 3."""
    ok = (a[:, 2] > 0) & (b[:, 2] > 0)
    if ok.sum() < 3:
        return np.inf
    scale = max(_size(a), _size(b), 1.0)
    return float(np.linalg.norm(a[ok, :2] - b[ok, :2], axis=1).mean() / scale)


def track_people(frames: Sequence[np.ndarray]) -> list[Track]:
    """Follow people through a camera's frames.

    Parameters
    ----------
    frames : sequence of (P_f, J, 3) float
        Per frame, each detected person's keypoints ``x, y`` (px) and confidence.

    Returns
    -------
    list of Track, in order of first appearance.
    """
    from scipy.optimize import linear_sum_assignment

    tracks: list[Track] = []
    for f, people in enumerate(frames):
        live = [t for t in tracks if f - t.frames[-1] <= MAX_GAP]
        taken: set[int] = set()
        if live and len(people):
            cost = np.array([[_cost(p, t.people[-1]) for t in live] for p in people])
            finite = np.where(np.isfinite(cost), cost, 1e6)
            rows, cols = linear_sum_assignment(finite)
            matched: dict[int, int] = {}
            for r, c in zip(rows, cols, strict=True):
                if cost[r, c] <= GATE:
                    matched[int(c)] = int(r)
            # OpenPose sometimes splits one body into two partial skeletons (the Pose2Sim demo's
            # cam 1, frame 37: upper and lower body): a leftover that fits the same track on
            # joints the matched one lacks is merged into it rather than started as a new person
            for c, r in matched.items():
                person = people[r].copy()
                for extra in range(len(people)):
                    if extra in matched.values() or extra in taken:
                        continue
                    other = people[extra]
                    shared = (other[:, 2] > 0) & (person[:, 2] > 0)
                    if shared.sum() <= SPLIT_OVERLAP and cost[extra, c] <= GATE:
                        fill = (other[:, 2] > 0) & (person[:, 2] <= 0)
                        person[fill] = other[fill]
                        taken.add(extra)
                live[c].frames.append(f)
                live[c].people.append(person)
                taken.add(r)
        for r, person in enumerate(people):
            if r not in taken and (person[:, 2] > 0).any():
                tracks.append(Track([f], [person]))
    return tracks


def chain(chosen: Track, tracks: Sequence[Track]) -> Track:
    """The chosen track extended by the non-overlapping tracks that continue it (rule 4)."""
    result = Track(list(chosen.frames), list(chosen.people))
    pool = [t for t in tracks if t is not chosen]
    while pool:
        best, best_cost = None, LINK_GATE
        used = set(result.frames)
        for t in pool:
            if used.intersection(t.frames):
                continue
            # result.frames is sorted: compare with the chain's last frame before t, first after
            link = np.inf
            at = bisect.bisect_left(result.frames, t.frames[0])
            if at > 0:
                link = min(link, _cost(t.people[0], result.people[at - 1]))
            if at < len(result.frames):
                link = min(link, _cost(t.people[-1], result.people[at]))
            if link <= best_cost:
                best, best_cost = t, link
        if best is None:
            break
        pool.remove(best)
        order = np.argsort(result.frames + best.frames, kind="stable")
        merged_f, merged_p = result.frames + best.frames, result.people + best.people
        result = Track([merged_f[i] for i in order], [merged_p[i] for i in order])
    return result


def _fundamental(a: Camera, b: Camera) -> np.ndarray:
    """``(3, 3)`` F with ``x_b^T F x_a = 0`` for undistorted pixels of the same world point."""
    R = b.R @ a.R.T
    t = b.t - R @ a.t
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    return np.linalg.inv(b.K).T @ tx @ R @ np.linalg.inv(a.K)


def _epipolar_median(xa: np.ndarray, xb: np.ndarray, F: np.ndarray) -> float:
    """Median symmetric epipolar distance (px) of the joints seen in both ``(F, J, 3)`` arrays."""
    ok = (xa[..., 2] > 0) & (xb[..., 2] > 0)
    if ok.sum() < MIN_COMMON:
        return np.inf
    pa = np.concatenate([xa[ok][:, :2], np.ones((int(ok.sum()), 1))], axis=1)
    pb = np.concatenate([xb[ok][:, :2], np.ones((int(ok.sum()), 1))], axis=1)
    lb = pa @ F.T  # epipolar lines in b
    la = pb @ F  # epipolar lines in a
    db = np.abs((lb * pb).sum(axis=1)) / np.hypot(lb[:, 0], lb[:, 1])
    da = np.abs((la * pa).sum(axis=1)) / np.hypot(la[:, 0], la[:, 1])
    return float(np.median(0.5 * (da + db)))


def choose_across_cameras(
    tracks: Sequence[Sequence[Track]],
    frame_index: Sequence[np.ndarray],
    n_frames: int,
    n_joints: int,
    cameras: Sequence[Camera] | None,
) -> list[int | None]:
    """Index of the performer's track in each camera (``None`` for a camera with no people).

    Parameters
    ----------
    tracks : per camera, its tracks
    frame_index : per camera, ``(F_c,) int``: the shared frame index of each of its frames
    n_frames, n_joints : size of the shared frame axis and of the layout
    cameras : per camera its calibration, or None to choose by score alone (rule 2)
    """
    choice: list[int | None] = [
        int(np.argmax([t.score for t in ts])) if ts else None for ts in tracks
    ]
    if cameras is None or len(tracks) < 2:
        return choice
    # every track on the shared frame axis, undistorted, for epipolar comparison
    shared: list[list[np.ndarray]] = []
    for ts, index, cam in zip(tracks, frame_index, cameras, strict=True):
        per_cam = []
        for t in ts:
            local = t.points(len(index), n_joints)
            local[..., :2] = cam.undistort_pixels(local[..., :2])
            full = np.zeros((n_frames, n_joints, 3))
            full[index] = local
            per_cam.append(full)
        shared.append(per_cam)
    funds = {
        (c, d): _fundamental(cameras[c], cameras[d])
        for c in range(len(cameras)) for d in range(len(cameras)) if c != d
    }
    for _ in range(len(tracks) + 2):
        changed = False
        for c, ts in enumerate(tracks):
            if len(ts) < 2:
                continue
            costs = []
            for k in range(len(ts)):
                pair = [
                    _epipolar_median(shared[c][k], shared[d][m], funds[(c, d)])
                    for d, m in enumerate(choice) if d != c and m is not None
                ]
                finite = [v for v in pair if np.isfinite(v)]
                costs.append(float(np.median(finite)) if finite else np.inf)
            if not np.isfinite(min(costs)):
                continue  # nothing to compare with: keep the score's choice
            best = int(np.argmin(costs))
            if best != choice[c]:
                choice[c], changed = best, True
        if not changed:
            break
    return choice
