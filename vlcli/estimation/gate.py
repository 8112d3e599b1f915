"""The validity gate: a pose that every marker it rests on agrees with, or no pose at all.

Any estimator runs behind it (:class:`PoseGate`); ``vl locate``, ``vl land`` and ``vl replay``
call the gate, never an estimator alone. Per frame:

1. **Fast path.** When the estimator used every detected marker and its pose explains every
   corner within the corner noise (the chi-square test of step 4), it is taken as it is; when
   the least-squares fit of all markers passes that test, they all agree and the estimator's
   pose (which may rest on some of them only) is taken if it is above the pad.
2. **Each marker votes.** Each marker's own hypothesis: with a camera file its pose (both
   branches of the planar ambiguity when its corners fit both), without one its homography.
   Marker ``j`` agrees with a hypothesis when its corners lie where the hypothesis puts them
   within what the corner noise allows, the hypothesis's own uncertainty included:
   ``r' S^-1 r <= chi2_{2n}(1 - ALPHA)`` with ``S = J C J' + N_j``, ``N_j`` the marker's
   corner noise (below).
3. The largest agreeing set is fitted together (least squares over its corners) and every
   marker is checked again against that fit, until the set no longer changes. The others are
   rejected and named; when they are as many as the set or more, no pose (a pad file wrong
   for most of what is in view must not be flown on what little agrees).
4. **The test.** The set's fit must leave residuals the corner noise explains, ``sum_j r_j'
   N_j^-1 r_j <= chi2_{2N-k}(1 - ALPHA)`` (``k`` = 6 pose or 8 homography parameters), and the
   camera must be in front of the pad: every point of the set in front of the lens, the
   camera above the pad (positive height).
5. The estimator runs on the set; its pose must put the camera above the pad too.
6. **The robust step**, only where 2-4 refuse: one marker (never two) is dropped when the rest
   then pass the test and either outvote it (it adds most to the chi-square of the fit of
   all; at least three markers left, with three times its corners) or its corners fit no
   pose even alone while each of the others alone fits well (a detector's blunder: a wrong
   pad file's markers are real squares, each fits alone). The pose names it in a note.

No consistent set (no two markers agree, two disjoint sets as large as each other, the test
failed) and no marker step 6 may drop: no pose, and a reason naming the markers and the error.

``N_j`` is the allowance of :class:`vlcli.estimation.noise.NoiseModel`: the detector's corner
noise (from the marker's size in the image), the camera model's own error (the camera file's
calibration RMS and projection uncertainty, or their defaults; a fraction of the image
diagonal without a camera file) and the pad's as-built tolerance (``tolerance_mm`` in the pad
file, as pixels at the marker's depth), added in quadrature; most of the camera model's and
the pad's part is an offset the marker's corners share (:func:`vlcli.estimation.noise.
whiten`), so a marker may sit off where the file puts it, but not change its shape. A refusal
names each part.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from vlcli.camera import CameraModel
from vlcli.errors import InputError, PluginError, VlError
from vlcli.estimation import fit, noise, rolling_shutter
from vlcli.estimation.attitude import as_attitude
from vlcli.estimation.homography import ground_to_image_homography, homography_jacobian
from vlcli.estimation.jacobian import pixel_jacobian
from vlcli.estimation.refine import stack
from vlcli.types import Detection, PoseEstimate
from vlcli.plugin_calls import call, wrong

ALPHA = 1e-6  # how often a test may refuse a good frame under the noise model
MODEL_PX = noise.DEFAULT_PROJECTION_PX  # a camera file that states no error of its own
UNCALIBRATED_MODEL_FRACTION = noise.UNCALIBRATED_MODEL_FRACTION
DROP_MIN_MARKERS = 3  # the robust step: markers left after dropping one ...
DROP_MIN_SHARE = 3.0  # ... holding at least three times the dropped marker's corners
DROP_KEPT_ALPHA = 0.01  # too few to outvote it: each kept marker alone fits at least this well


@dataclass(frozen=True)
class GateResult:
    """What the gate decided for one frame."""

    pose: PoseEstimate | None  # None: refused (see ``reason``)
    used_ids: tuple[int, ...]  # the markers the pose rests on
    rejected_ids: tuple[int, ...]  # detected markers that disagreed, dropped
    reason: str | None = None  # why no pose, naming the markers and the error
    dropped_id: int | None = None  # the one marker the robust step dropped (step 6), if any

    @property
    def found(self) -> bool:
        return self.pose is not None


@functools.lru_cache(maxsize=512)
def chi2_limit(dof: int, alpha: float = ALPHA) -> float:
    """The chi-square value exceeded with probability ``alpha`` at ``dof`` degrees of freedom."""
    from scipy.stats import chi2

    return float(chi2.isf(alpha, dof))


@dataclass(frozen=True)
class _Hypothesis:
    params: object  # a CameraPose, or a (3, 3) ground-to-image homography
    cov: np.ndarray  # (k, k)


@dataclass(frozen=True)
class _Vote:
    members: tuple[int, ...]  # indices into the detections
    stats: tuple[float, ...]  # r' S^-1 r of every detection
    hypothesis: _Hypothesis


def _ids(dets, members) -> str:
    ids = [str(dets[i].marker_id) for i in members]
    return ids[0] if len(ids) == 1 else ", ".join(ids[:-1]) + " and " + ids[-1]


class _PoseModel:
    """Hypotheses are camera poses (a camera file is known)."""

    k = 6

    def __init__(self, camera: CameraModel) -> None:
        self.camera = camera

    def hypotheses(self, det: Detection, allowance, attitude) -> list[_Hypothesis]:
        f = fit.solve(self.camera, [det], attitude)
        if f is None:
            return []
        out = []
        for cand in (f.choice.best, f.choice.other):
            if cand is None or cand.J is None:
                continue
            Jw = noise.whiten(cand.J, allowance.independent_px2, allowance.shared_px2)
            out.append(_Hypothesis(cand.pose, np.linalg.pinv(Jw.T @ Jw)))
        return out

    def predict(self, params, points_pad: np.ndarray):
        """Pixels (N, 2) of pad points, their Jacobian (2N, k) and which are in front (N,)."""
        in_front = params.pad_to_cam(points_pad)[:, 2] > 0
        px, J = pixel_jacobian(self.camera, params, points_pad)
        return px, J, in_front

    def fit(self, dets: list[Detection], allowances, attitude) -> list[_Hypothesis]:
        f = fit.solve(self.camera, dets, attitude)
        if f is None:
            return []
        points = np.concatenate([np.asarray(d.points_pad_m, dtype=float) for d in dets])
        corners = np.concatenate([np.asarray(d.corners_px, dtype=float).reshape(-1, 2)
                                  for d in dets])
        blocks = _blocks(dets, allowances)
        branches = (f.choice.best,) if f.choice.resolved_by != "unresolved" \
            else (f.choice.best, f.choice.other)
        return [self._weighted(c.pose, points, corners, blocks) for c in branches
                if c is not None]

    def _weighted(self, pose, points, corners, blocks, steps: int = 5) -> _Hypothesis:
        """Gauss-Newton from ``pose`` on the reprojection error weighed by the corner noise:
        the chi-square test needs the weighted minimum (the estimators' own fits weigh every
        corner alike, which a small, noisy marker can pull)."""
        import cv2

        from vlcli.geometry import CameraPose

        for _ in range(steps):
            px, J = pixel_jacobian(self.camera, pose, points)
            Jw, rw = _whitened(J, (corners - px).ravel(), blocks)
            try:
                step = np.linalg.solve(Jw.T @ Jw, Jw.T @ rw)
            except np.linalg.LinAlgError:
                break
            R = cv2.Rodrigues(step[3:].reshape(3, 1))[0] @ pose.R_pad_cam
            pose = CameraPose(R, pose.t_pad_cam_m + step[:3])
            if np.abs(step).max() < 1e-10:
                break
        _, J = pixel_jacobian(self.camera, pose, points)
        Jw, _ = _whitened(J, None, blocks)
        return _Hypothesis(pose, np.linalg.pinv(Jw.T @ Jw))

    @staticmethod
    def above(params) -> bool:
        return float(params.t_pad_cam_m[2]) > 0


class _HomographyModel:
    """Hypotheses are pad-to-image homographies (no camera file: the focal length is unknown)."""

    k = 8

    def hypotheses(self, det: Detection, allowance, attitude) -> list[_Hypothesis]:
        return self.fit([det], [allowance], attitude)

    def predict(self, params, points_pad: np.ndarray):
        world = points_pad[:, :2]
        h = params.ravel()
        w = h[6] * world[:, 0] + h[7] * world[:, 1] + 1.0
        px, J = homography_jacobian(params, world)
        return px, J, w > 0

    def fit(self, dets: list[Detection], allowances, attitude) -> list[_Hypothesis]:
        world = np.concatenate([np.asarray(d.points_pad_m, dtype=float)[:, :2] for d in dets])
        image = np.concatenate([np.asarray(d.corners_px, dtype=float).reshape(-1, 2)
                                for d in dets])
        try:
            H = ground_to_image_homography(world, image)
        except (np.linalg.LinAlgError, ValueError):
            return []
        if not np.all(np.isfinite(H)):
            return []
        H = H / H[2, 2]
        _, J = homography_jacobian(H, world)
        Jw, _ = _whitened(J, None, _blocks(dets, allowances))
        return [_Hypothesis(H, np.linalg.pinv(Jw.T @ Jw))]

    @staticmethod
    def above(params) -> bool:
        return True  # the estimator's pose is checked


def _blocks(dets, allowances) -> list[tuple[int, int, float, float]]:
    """Per detection: its first row, its rows (2 per point) and its noise ``a``, ``b``."""
    out, i = [], 0
    for d, a in zip(dets, allowances):
        n = 2 * len(d.points_pad_m)
        out.append((i, n, a.independent_px2, a.shared_px2))
        i += n
    return out


def _whitened(J, r, blocks):
    """``J`` (and ``r`` unless None) whitened marker by marker (:func:`noise.whiten`)."""
    Jw = np.empty_like(J)
    rw = None if r is None else np.empty_like(r)
    for i, n, a, b in blocks:
        Jw[i:i + n] = noise.whiten(J[i:i + n], a, b)
        if r is not None:
            rw[i:i + n] = noise.whiten(r[i:i + n], a, b)
    return Jw, rw


class PoseGate:
    """A registered estimator behind the validity gate: ``PoseGate(estimator, camera)``, then
    ``gate.estimate(detections, attitude=None, image_size_px=None) -> GateResult`` per frame.

    ``estimator`` is any object with the estimator contract (vlcli/hookspecs.py,
    ``register_estimators``); ``camera`` the same :class:`CameraModel` (or ``None``) it was
    built with; ``pad`` the pad whose ``tolerance_mm`` the allowance takes (default: the
    estimator's ``pad`` attribute, if any; without one the default tolerance)."""

    def __init__(self, estimator, camera: CameraModel | None, name: str | None = None,
                 pad=None) -> None:
        self.estimator, self.camera = estimator, camera
        self.name = name or getattr(estimator, "name", type(estimator).__name__)
        self._model = _PoseModel(camera) if camera is not None else _HomographyModel()
        own = getattr(estimator, "noise", None)  # joint's: the same allowances, computed once
        if isinstance(own, noise.NoiseModel) and own.camera is camera \
                and (pad is None or own.pad is pad):
            self.noise = own
        else:
            self.noise = noise.NoiseModel(camera, pad if pad is not None
                                          else getattr(estimator, "pad", None))

    @classmethod
    def from_registry(cls, estimator_name: str, pad, camera: CameraModel | None,
                      registry=None, **options) -> PoseGate:
        """The registered estimator ``estimator_name`` for this pad and camera, gated;
        ``options`` go to its factory (e.g. ``planar``'s ``focal_px``)."""
        from vlcli import plugins

        registry = registry or plugins.registry()
        factory = registry.get("estimators", estimator_name).factory
        return cls(factory(pad, camera, **options), camera, estimator_name, pad)

    # --- per frame ---------------------------------------------------------------------------

    def estimate(self, detections, attitude=None, image_size_px=None,
                 motion=None) -> GateResult:
        """The estimator's pose from the markers that agree with one another, or a refusal.
        ``image_size_px`` (width, height) is needed without a camera file. ``motion`` (a
        :class:`vlcli.estimation.rolling_shutter.CameraMotion`, the camera's over the frame):
        with a camera file that states a rolling shutter, the corners are first moved to the
        frame's time; without it the allowance takes in the skew an unknown motion may
        leave."""
        dets = list(detections)
        self._last_error = None
        if not dets:
            return GateResult(None, (), (), "no pad marker found")
        readout = self.noise.readout_s
        self.noise.motion_known = readout > 0 and motion is not None and motion.finite
        if self.noise.motion_known:
            dets = rolling_shutter.undo(dets, self.camera, motion, readout)
        attitude = as_attitude(attitude)
        self._size = image_size_px
        sigmas = self._sigmas(dets, image_size_px)
        first = self._run(dets, attitude, image_size_px)
        if first is not None and self._passes_as_is(first, dets, sigmas):
            return GateResult(_yaw_checked(first, dets), tuple(first.marker_ids), ())
        if len(dets) > 1 and any(self._passes(h.params, dets, sigmas)
                                 for h in self._model.fit(dets, sigmas, attitude)):
            members, why = tuple(range(len(dets))), None  # all agree: no vote needed
        else:
            members, why = self._consistent_set(dets, sigmas, attitude)
        dropped = None
        if members is None:
            members, dropped = self._drop_one(dets, sigmas, attitude)
            if members is None:
                return GateResult(None, (), tuple(d.marker_id for d in dets), why)
        used = [dets[i] for i in members]
        rejected = [i for i in range(len(dets)) if i not in members]
        pose = first if not rejected else self._run(used, attitude, image_size_px)
        rejected_ids = tuple(dets[i].marker_id for i in rejected)
        if pose is None:
            return GateResult(None, (), rejected_ids, self._last_error or
                              f"the {self.name} estimator found no pose from markers "
                              f"{_ids(dets, members)}")
        if not float(pose.t_pad_cam_m[2]) > 0:
            return GateResult(None, (), tuple(d.marker_id for d in dets),
                              f"the {self.name} estimator put the camera below the pad "
                              f"(height {pose.t_pad_cam_m[2]:.3f} m) from markers "
                              f"{_ids(dets, members)}")
        if dropped is not None:
            pose = _with_notes(pose, (dropped[1],))
            return GateResult(_yaw_checked(pose, used), tuple(pose.marker_ids), rejected_ids,
                              dropped_id=dets[dropped[0]].marker_id)
        if rejected:
            pose = _with_notes(pose, self._rejection_notes(dets, sigmas, members, attitude))
        return GateResult(_yaw_checked(pose, used), tuple(pose.marker_ids), rejected_ids)

    # --- pieces -------------------------------------------------------------------------------

    def _run(self, dets, attitude, image_size_px) -> PoseEstimate | None:
        """The estimator's pose; an estimator that cannot work with these markers (e.g. too
        little perspective for the uncalibrated focal length) gives none. Input errors (no
        image size without a camera file) still stop the run."""
        try:
            pose = call("estimator", self.name, "estimate", self.estimator.estimate, dets,
                        attitude=attitude, image_size_px=image_size_px)
        except (InputError, PluginError):
            raise
        except VlError as exc:
            self._last_error = str(exc)
            return None
        if pose is not None and not isinstance(pose, PoseEstimate):
            raise wrong("estimator", self.name, "estimate", pose, "a PoseEstimate or None")
        return pose

    def _sigmas(self, dets, image_size_px) -> list:
        """Each detection's :class:`noise.Allowance`."""
        self._allowances = self.noise.allowances(dets, image_size_px)
        return self._allowances

    def _residuals(self, params, dets):
        """Per detection: corner offsets (n, 2) from the prediction, its Jacobian (2n, k),
        all in front; one projection for all of them."""
        points, corners = stack(dets)
        px, J, front = self._model.predict(params, points)
        r = corners - px
        out, i = [], 0
        for d in dets:
            n = len(d.points_pad_m)
            out.append((r[i:i + n], J[2 * i:2 * (i + n)], bool(front[i:i + n].all())))
            i += n
        return out

    def _chi2(self, params, dets, sigmas) -> tuple[float, bool]:
        """sum r' N^-1 r over ``dets`` at ``params``, and whether all are in front; ``sigmas``
        None: the plain sum of squared offsets."""
        total, front = 0.0, True
        for j, (r, _, ok) in enumerate(self._residuals(params, dets)):
            total += float(np.vdot(r, r)) if sigmas is None else noise.chi2_of(
                r, sigmas[j].independent_px2, sigmas[j].shared_px2)
            front &= ok
        return total, front

    def _passes(self, params, dets, sigmas) -> bool:
        dof = 2 * sum(len(d.points_pad_m) for d in dets) - self._model.k
        total, front = self._chi2(params, dets, sigmas)
        return front and self._model.above(params) and (dof <= 0 or total <= chi2_limit(dof))

    def _passes_as_is(self, pose: PoseEstimate, dets, sigmas) -> bool:
        """The estimator used every marker and its pose explains them all. This runs on every
        good frame: one projection of all corners, the sums in plain Python."""
        if self.camera is None or len(pose.marker_ids) != len(dets) \
                or sorted(pose.marker_ids) != sorted(d.marker_id for d in dets):
            return False
        if not float(pose.t_pad_cam_m[2]) > 0:
            return False
        points = np.concatenate([d.points_pad_m for d in dets])
        depth = (points - pose.t_pad_cam_m) @ pose.R_pad_cam[:, 2]
        if depth.min() <= 0:
            return False
        res = pose.residuals_px
        if res is None or len(res) != len(points):  # the estimator did not say: project
            corners = np.concatenate([det.corners_px for det in dets]).reshape(-1, 2)
            res = self.camera.project((points - pose.t_pad_cam_m) @ pose.R_pad_cam) - corners
        pts = res.tolist()
        total, i = 0.0, 0
        for det, a in zip(dets, sigmas):
            n = len(det.points_pad_m)
            total += noise.chi2_of(pts[i:i + n], a.independent_px2, a.shared_px2)
            i += n
        return total <= chi2_limit(2 * len(pts) - self._model.k)

    def _vote(self, hyp: _Hypothesis, dets, sigmas) -> _Vote:
        members, stats = [], []
        for j, ((r, J, front), a) in enumerate(zip(self._residuals(hyp.params, dets), sigmas)):
            n = len(r)
            r = r.ravel()
            S = J @ hyp.cov @ J.T + a.independent_px2 * np.eye(2 * n) \
                + a.shared_px2 * np.kron(np.ones((n, n)), np.eye(2))
            try:
                m = float(r @ np.linalg.solve(S, r))
            except np.linalg.LinAlgError:
                m = math.inf
            stats.append(m if front else math.inf)
            if front and m <= chi2_limit(len(r)):
                members.append(j)
        return _Vote(tuple(members), tuple(stats), hyp)

    def _consistent_set(self, dets, sigmas, attitude):
        """The indices of the largest set of markers that agree, or (None, reason)."""
        votes = []
        for i, (d, s) in enumerate(zip(dets, sigmas)):
            for hyp in self._model.hypotheses(d, s, attitude):
                votes.append(self._vote(hyp, dets, sigmas))
        votes = [v for v in votes if v.members]
        if not votes:
            return None, self._refusal(dets, sigmas, attitude, "no marker gives a pose")
        best = max(votes, key=lambda v: (len(v.members), -sum(v.stats[i] for i in v.members)))
        members = best.members
        hyps = [best.hypothesis]
        for _ in range(4):  # refit the set, check every marker against the fit again
            hyps = self._model.fit([dets[i] for i in members],
                                   [sigmas[i] for i in members], attitude)
            if not hyps:
                break
            again = max((self._vote(h, dets, sigmas) for h in hyps),
                        key=lambda v: (len(v.members), -sum(v.stats[i] for i in v.members)))
            if again.members == members or not again.members:
                break
            members = again.members
        else:
            hyps = self._model.fit([dets[i] for i in members], [sigmas[i] for i in members],
                                   attitude)
        if len(members) < 2 and len(dets) > 1:
            return None, self._refusal(dets, sigmas, attitude, "no two of them agree on a pose")
        rivals = [v for v in votes if len(v.members) == len(members)
                  and not set(v.members) & set(members)]
        if rivals:
            return None, (f"markers {_ids(dets, members)} and markers "
                          f"{_ids(dets, rivals[0].members)} give two different poses")
        others = [i for i in range(len(dets)) if i not in members]
        if len(others) >= len(members):
            return None, (f"no consistent pose: markers {_ids(dets, members)} agree, but "
                          f"markers {_ids(dets, others)} disagree with them, as many or more: "
                          "the pad file is wrong for most of what is in view")
        fitted = [dets[i] for i in members]
        if not hyps or not any(self._passes(h.params, fitted, [sigmas[i] for i in members])
                               for h in hyps):
            return None, self._refusal(dets, sigmas, attitude, "they do not fit one pose",
                                       members)
        return members, None

    def _drop_one(self, dets, sigmas, attitude):
        """The robust step (6): one marker dropped when the rest then pass the test, and
        either they outvote it (the worst of the fit of all, by its share of the chi-square;
        at least three markers left, with three times its corners) or it is the one marker
        whose corners fit no pose even alone while each of the others alone fits well (p >=
        ``DROP_KEPT_ALPHA``): a wrong pad file's markers are real squares, each fits alone.
        ``(members, (index, note))``, or ``(None, None)``: the refusal stands. One marker
        only, never two."""
        if len(dets) < 2:
            return None, None
        counts = [len(d.points_pad_m) for d in dets]
        best = None
        for hyp in self._model.fit(dets, sigmas, attitude):
            parts = [noise.chi2_of(r, a.independent_px2, a.shared_px2) if front else math.inf
                     for (r, _, front), a in zip(self._residuals(hyp.params, dets), sigmas)]
            if best is None or sum(parts) < sum(best):
                best = parts
        if best is None:
            return None, None
        worst = int(np.argmax(best))
        rest = tuple(i for i in range(len(dets)) if i != worst)
        why = "outnumbered"
        if len(rest) < DROP_MIN_MARKERS or \
                sum(counts[i] for i in rest) < DROP_MIN_SHARE * counts[worst]:
            # too few to outvote it: dropped only if its corners are no square's image at all
            # (a detector's blunder; a wrong pad file's markers are real squares, each fits)
            p = [self._alone(d, a, attitude) for d, a in zip(dets, sigmas)]
            alone = [i for i, pi in enumerate(p) if pi is not None and pi < ALPHA]
            if None in p or len(alone) != 1 or \
                    any(pi < DROP_KEPT_ALPHA for i, pi in enumerate(p) if i != alone[0]):
                return None, None
            worst, why = alone[0], "alone"
            rest = tuple(i for i in range(len(dets)) if i != worst)
        kept, kept_sigmas = [dets[i] for i in rest], [sigmas[i] for i in rest]
        hyps = [h for h in self._model.fit(kept, kept_sigmas, attitude)
                if self._passes(h.params, kept, kept_sigmas)]
        if not hyps:
            return None, None
        d = dets[worst]
        ((r, _, front),) = self._residuals(hyps[0].params, [d])
        kept_ids = ("markers " if len(rest) > 1 else "marker ") + _ids(dets, rest)
        text = (f"marker {d.marker_id} dropped: the markers together fail the chi-square test "
                f"(its corners add {best[worst]:.3g} of {sum(best):.3g}, the limit "
                f"{chi2_limit(2 * sum(counts) - self._model.k):.3g}); "
                + (f"without it {kept_ids} pass" if why == "outnumbered" else
                   "its corners fit no pose even alone (the detector's quadrilateral is wrong) "
                   f"and {kept_ids} " + ("pass" if len(rest) > 1 else "passes")))
        if front:
            rms = math.sqrt(float(np.vdot(r, r)) / (2 * len(r)))
            text += (f", and its corners lie {rms:.3g} px RMS per axis from where they put "
                     f"them ({self._allowed(rms, [self._allowances[worst]])})")
        return rest, (worst, text)

    def _alone(self, det, sigma, attitude) -> float | None:
        """The p-value of one marker's corners fitted on their own (the chi-square test's
        tail); None when they cannot fail it (no degrees of freedom left: a homography, or
        too few corners) or no pose was found to test."""
        from scipy.stats import chi2

        dof = 2 * len(det.points_pad_m) - self._model.k
        hyps = self._model.fit([det], [sigma], attitude) if dof > 0 else []
        if not hyps:
            return None
        best = min(self._chi2(h.params, [det], [sigma])[0] for h in hyps)
        return float(chi2.sf(best, dof))

    def _refusal(self, dets, sigmas, attitude, what: str, members=None) -> str:
        members = tuple(range(len(dets))) if members is None else members
        subset = [dets[i] for i in members]
        text = f"no consistent pose: markers {_ids(dets, members)}: {what}"
        hyps = self._model.fit(subset, [sigmas[i] for i in members], attitude) \
            if sum(len(d.points_pad_m) for d in subset) >= 4 else []
        if hyps:
            total, _ = self._chi2(hyps[0].params, subset, None)
            n = sum(len(d.points_pad_m) for d in subset)
            rms = math.sqrt(total / (2 * n))
            text += f" (fitted together they leave {rms:.3g} px RMS per axis; " \
                    + self._allowed(rms, [self._allowances[i] for i in members]) + ")"
        return text

    def _allowed(self, rms_px: float, allowances) -> str:
        """The allowance, by part, and what it would take to explain ``rms_px``."""
        text = self.noise.describe(allowances, self._size)
        excess = self.noise.excess(rms_px, allowances, self._size) \
            if rms_px > self.noise_rms(allowances) else ""
        return text + ("; " + excess if excess else "")

    @staticmethod
    def noise_rms(allowances) -> float:
        return math.sqrt(sum(a.total_px**2 for a in allowances) / max(len(allowances), 1))

    def _rejection_notes(self, dets, sigmas, members, attitude) -> tuple[str, ...]:
        hyps = self._model.fit([dets[i] for i in members], [sigmas[i] for i in members],
                               attitude)
        notes = []
        for j, d in enumerate(dets):
            if j in members:
                continue
            text = f"marker {d.marker_id} rejected: it disagrees with markers {_ids(dets, members)}"
            if hyps:
                ((r, _, front),) = self._residuals(hyps[0].params, [d])
                rms = math.sqrt(float(np.vdot(r, r)) / (2 * len(r)))
                text += (f" (its corners lie {rms:.3g} px RMS per axis from where they put "
                         f"them; {self._allowed(rms, [self._allowances[j]])})" if front else
                         " (they put it behind the camera)")
            notes.append(text)
        return tuple(notes)


YAW_UNRESOLVED = ("the pad's yaw is known only up to a quarter turn: the squares that show it "
                  "are out of view")


def _yaw_checked(pose: PoseEstimate, used) -> PoseEstimate:
    """Carry a detector's unresolved quarter turn into the pose."""
    if all(getattr(d, "yaw_resolved", True) for d in used):
        return pose
    return replace(_with_notes(pose, (YAW_UNRESOLVED,)), yaw_resolved=False)


def _with_notes(pose: PoseEstimate, notes: tuple[str, ...]) -> PoseEstimate:

    return replace(pose, notes=tuple(pose.notes) + tuple(notes))
