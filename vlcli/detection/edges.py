"""Sub-pixel corners of dark or light quadrilaterals: where their edges, fitted to sub-pixel
edge points, meet.

Each edge point is the centroid of the grey-level gradient across the edge, counting only the
step of the quadrilateral's own dark-to-light kind: neighbouring edges that step the other way
(a marker's inner cells, a pattern's next square, the sheet's edge) do not pull it. The work is
a few array operations for all quadrilaterals of a frame together.

With a camera model, the edge points are undistorted first and each edge fitted with a straight
line there, where a straight edge on the pad is straight; the corners are distorted back to
pixels. Without one, long edges are fitted with a curve in pixels (lens distortion bends them),
shorter ones with a line, which leaves a wide lens's bend in the corners (~1 px).
"""

from __future__ import annotations

import numpy as np

MAX_REACH_PX = 3.0  # how far across an edge it is searched, each way
_STEP_PX = 0.5
_MATCH = 2  # samples either side of a step: the matched filter's span (2.5 px)
_NEAR_PX = 1.5  # an edge point: the centroid of the steps within about this of the strongest
_SHIFTS = 3  # mean-shift steps of that centroid (Gaussian weights, sigma _NEAR_PX)
_POINTS_PER_EDGE = 8
_ALONG = np.linspace(0.12, 0.88, _POINTS_PER_EDGE)  # where on each edge, away from corners
_OFFSETS = np.arange(-MAX_REACH_PX, MAX_REACH_PX + 1e-9, _STEP_PX)
_MIDS = (_OFFSETS[1:] + _OFFSETS[:-1]) / 2
_MIN_STEP = 8.0  # grey levels: weaker edges are not measured
_MIN_POINTS = 3  # per edge
_FOUND_POINTS = _POINTS_PER_EDGE // 2  # an edge with fewer edge points is looked for again
# An edge point steps across its window by at least this share of the quadrilateral's
# contrast (this percentile of its points' steps: most of them lie on its edges).
_EDGE_SHARE, _CONTRAST_PERCENTILE = 0.4, 75
_MID_SHARE = 0.5  # and it is found mid-window where the grey levels either side differ by this
_PASSES = 2  # at most, after the first
_BOX = 3  # px: the wide search's step is the mean grey level this far out minus this far in
_INLIER_PX = 1.5  # the wide search's points on an edge's line
CURVED_EDGE_PX = 120.0  # edges this long are fitted with a curve: lens distortion bends them


def refine_quads(gray: np.ndarray, corners_px: np.ndarray, dark_inside: np.ndarray,
                 reach_px: np.ndarray, camera=None) -> np.ndarray:
    """Refined corners (M, 4, 2) of quadrilaterals (M, 4, 2): :func:`refine_quads_sigma`'s
    corners."""
    return refine_quads_sigma(gray, corners_px, dark_inside, reach_px, camera)[0]


def refine_quads_sigma(gray: np.ndarray, corners_px: np.ndarray, dark_inside: np.ndarray,
                       reach_px: np.ndarray, camera=None) -> tuple[np.ndarray, np.ndarray]:
    """Refined corners (M, 4, 2) of quadrilaterals (M, 4, 2), clockwise on screen, in the
    image's (distorted) pixels, and each quadrilateral's corner sigma (M,): px per axis, what
    the scatter of its edge points about the fitted edges puts into the corners (NaN where
    the corners were not refined). It grows with the image's noise over the edges' contrast
    (a dim, gained-up frame; glare washing an edge out), which a marker's size cannot say.

    ``dark_inside`` (M,) says which side is dark; ``reach_px`` (M,) how far from each edge the
    image belongs to that edge alone (clipped to 1..MAX_REACH_PX); ``camera`` (a
    :class:`vlcli.camera.CameraModel`, optional) the lens, whose distortion is then taken out
    before the edges are fitted. A quadrilateral whose edges cannot all be measured keeps its
    corners.
    """
    quads = np.asarray(corners_px, dtype=np.float64).reshape(-1, 4, 2)
    if len(quads) == 0:
        return quads.copy(), np.zeros(0)
    # NaN and inf stand for edges without points and parallel lines, and are checked for:
    # silenced once per call here (each np.errstate costs ~10 us right after the detector ran)
    with np.errstate(invalid="ignore", divide="ignore"):
        return _refine(gray, quads, dark_inside, reach_px, camera)


def _refine(gray, quads, dark_inside, reach_px, camera):
    """:func:`refine_quads_sigma` on quadrilaterals (M, 4, 2), M > 0."""
    m = len(quads)
    dark = np.asarray(dark_inside, dtype=bool).reshape(m)
    wide = np.asarray(reach_px, dtype=np.float64).reshape(m)
    out, sigma, good, centred = _refined(gray, quads, dark, wide, camera)
    # An outline off by more than half the window somewhere (its edge points cut by the
    # window's end, pulled in) or an edge not found along most of its length (low light:
    # noise merged with the marker in OpenCV's threshold, its corner far out): refined again,
    # from the refined corners or, for a marker larger than the window, from its edges
    # looked for over most of a cell (the reach).
    redo = np.flatnonzero(~centred.all(axis=1) & (good | (wide > MAX_REACH_PX)))
    if len(redo):
        wide_search = wide[redo] > MAX_REACH_PX
        start = out[redo].copy()
        if wide_search.any():
            i = redo[wide_search]
            # the edges found where they were looked for in that window still, the others wide
            start[wide_search] = _searched(gray, quads[i], dark[i], np.where(
                centred[i], MAX_REACH_PX, wide[i][:, None]))
        ok = np.isfinite(start).all(axis=(1, 2))
        redo, start = redo[ok], start[ok]
        for _ in range(_PASSES):
            if not len(redo):
                break
            out2, sigma2, good2, centred2 = _refined(gray, start, dark[redo], wide[redo], camera)
            redo, start = redo[good2], out2[good2]
            out[redo], sigma[redo] = start, sigma2[good2]
            again = ~centred2[good2].all(axis=1)
            redo, start = redo[again], start[again]
    return out, sigma


def _refined(gray: np.ndarray, quads: np.ndarray, dark: np.ndarray, reach_px: np.ndarray,
             camera):
    """One refinement pass: corners (M, 4, 2) (the given ones where it failed), sigma (M,)
    (NaN there), whether they were refined (M,) and, per edge (M, 4), whether it was found
    mid-window along at least half its length (False throughout where not refined)."""
    m = len(quads)
    along = quads[:, _NEXT] - quads  # (M, 4, 2): edge i runs from corner i to corner i+1
    normal = along[..., ::-1] * _FLIP  # outward for a clockwise quadrilateral
    normal /= np.maximum(np.hypot(normal[..., 0], normal[..., 1]), 1e-9)[..., None]
    # sample points: P along each edge, K across it
    base = quads[:, :, None, :] + _ALONG_COL * along[:, :, None, :]  # (M, 4, P, 2)
    k = len(_OFFSETS)
    profile = _bilinear(gray, _samples(base, _OFFSETS_COL, normal)).reshape(-1, k)
    reach = np.minimum(np.maximum(reach_px.astype(np.float32).reshape(m, 1), 1.0), MAX_REACH_PX)
    # the window's masks and weights: they change with the reach only at its quarter pixels
    quarters = 4 * reach[:, 0]
    q = np.floor(np.where(np.isnan(quarters), _NAN_ROW, quarters)).astype(np.intp)
    light = (~dark.reshape(m)).astype(np.intp)
    window = _WINDOW[q, light]  # (M, K-1)
    step = (profile[:, 1:] - profile[:, :-1]).reshape(m, -1, k - 1) * window[:, None, :]
    # Where the edge is: the largest step over a few samples (a matched filter: noise adds
    # up little over them), and its centroid over the steps within _NEAR_PX of it: in a noisy
    # frame noise steps over the whole window would pull the centroid to the window's middle
    # (the initial line).
    c = np.zeros(step.shape[:2] + (k,), np.float32)
    np.cumsum(step, axis=2, out=c[..., 1:])
    strength = np.where(_IN_WINDOW[q][:, None, :], c[..., _HI] - c[..., _LO], -np.inf)
    at = strength.argmax(axis=2)
    net = strength.max(axis=2)  # (M, 4P)
    edge_at = _MIDS32[at]
    positive = np.maximum(step, 0.0)
    weight = positive * (np.abs(_MIDS32 - edge_at[..., None]) <= _NEAR_PX)
    total = weight.sum(axis=2)  # (M, 4P)
    # An edge point steps by a good share of the quadrilateral's contrast there; noise alone
    # steps as often against the edge's sense as with it, so its net over a few samples is
    # small.
    contrast = _row_percentile(net)[:, None]
    ok = ((total > _MIN_STEP) & (net > _EDGE_SHARE * contrast)).reshape(m, 4, -1)
    # Every edge found along most of its length mid-window (not cut by the window's end):
    # the mean grey level outside the initial line exceeds the mean inside it by a good share
    # of the contrast (measured so at fixed samples, noise rarely passes for an edge).
    across = (profile.reshape(m, -1, k) * _HALVES[q, light][:, None, :]).sum(axis=2)
    level = _row_percentile(across)[:, None]
    mid = (across > _MID_SHARE * level).reshape(m, 4, -1)
    found = (ok & mid).sum(axis=2) >= _FOUND_POINTS  # (M, 4) per edge
    # the centroid of the steps weighted by a Gaussian about it (mean shift from the
    # strongest step): a symmetric edge's centre is where it settles, whatever the grid
    shift = edge_at
    for _ in range(_SHIFTS):
        w = positive * np.exp(-0.5 * ((_MIDS32 - shift[..., None]) / _NEAR_PX) ** 2)
        shift = (w @ _MIDS32) / np.maximum(w.sum(axis=2), 1e-6)
    shift = shift.reshape(m, 4, -1)
    if camera is not None and any(camera.distortion):
        points = base + shift[..., None] * normal[:, :, None, :]
        out, rss = _undistorted_corners(camera, points, ok)
        s0 = ok.sum(axis=2)
        good = (s0 >= _MIN_POINTS).all(axis=1) & np.isfinite(out).all(axis=(1, 2)) \
            & (np.abs(out - quads).max(axis=(1, 2)) <= reach[:, 0] + 1.5)
        return np.where(good[:, None, None], out, quads), _sigma(ok, rss, 2, good), good, \
            found & good[:, None]
    # Each edge as shift = alpha + beta t (+ gamma t^2 on long edges, which lens distortion
    # bends) across its initial line, t running 0..1 from its first corner to the next.
    w = ok.astype(np.float64)
    ws = w * shift
    s0, s1, s2 = w.sum(axis=2), w @ _ALONG, w @ _ALONG_SQ
    sy, sty = ws.sum(axis=2), ws @ _ALONG
    beta = (s0 * sty - s1 * sy) / (s0 * s2 - s1 * s1)
    alpha = (sy - beta * s1) / s0
    gamma = np.zeros_like(alpha)
    long = (np.hypot(along[..., 0], along[..., 1]).min(axis=1) >= CURVED_EDGE_PX) \
        & (s0 >= 4).all(axis=1)
    if long.any():
        alpha[long], beta[long], gamma[long] = _quadratic(w[long], ws[long])
    # the tangents at both ends of each edge; corner i: edge i-1's end, edge i's start
    start_p = quads + alpha[..., None] * normal
    start_d = along + beta[..., None] * normal
    end_p = (quads + along + (alpha + beta + gamma)[..., None] * normal)[:, _PREV]
    end_d = (along + (beta + 2 * gamma)[..., None] * normal)[:, _PREV]
    u = _cross(start_p - end_p, start_d) / _cross(end_d, start_d)
    out = end_p + u[..., None] * end_d
    fitted = alpha[..., None] + beta[..., None] * _ALONG + gamma[..., None] * _ALONG_SQ
    rss = (w * (shift - fitted) ** 2).sum(axis=2)
    good = (s0 >= _MIN_POINTS).all(axis=1) & np.isfinite(out).all(axis=(1, 2)) \
        & (np.abs(out - quads).max(axis=(1, 2)) <= reach[:, 0] + 1.5)
    params = np.where(long, 3, 2)[:, None]
    return np.where(good[:, None, None], out, quads), _sigma(ok, rss, params, good), good, \
        found & good[:, None]


def _searched(gray: np.ndarray, quads: np.ndarray, dark: np.ndarray,
              reach_px: np.ndarray) -> np.ndarray:
    """Quadrilaterals (M, 4, 2) whose edges were looked for up to ``reach_px`` (M, 4, per
    edge) either side of the given ones (whole pixels; each point where the grey level steps
    most, in the edge's sense, over _BOX px), each edge the line most of its points lie on
    (within ``_INLIER_PX``); NaN where an edge has fewer than ``_MIN_POINTS`` such points."""
    m = len(quads)
    reach = int(np.ceil(reach_px.max()))
    offsets = np.arange(-reach - _BOX, reach + _BOX + 1, dtype=np.float64)
    along = quads[:, _NEXT] - quads
    normal = along[..., ::-1] * _FLIP
    normal /= np.maximum(np.hypot(normal[..., 0], normal[..., 1]), 1e-9)[..., None]
    base = quads[:, :, None, :] + _ALONG_COL * along[:, :, None, :]  # (M, 4, P, 2)
    profile = _bilinear(gray, _samples(base, offsets[:, None], normal)).astype(np.float64)
    # (M, 4, P, K)
    c = np.concatenate([np.zeros(profile.shape[:-1] + (1,)), np.cumsum(profile, axis=-1)],
                       axis=-1)
    i = np.arange(len(offsets) - 2 * _BOX) + _BOX  # the offsets -reach..reach
    # the mean of the _BOX samples outside each offset minus the mean of those inside it
    strength = ((c[..., i + _BOX + 1] - c[..., i + 1]) - (c[..., i] - c[..., i - _BOX])) / _BOX
    strength *= np.where(dark, 1.0, -1.0)[:, None, None, None]
    strength = np.where(np.abs(offsets[i]) > reach_px[:, :, None, None], -np.inf, strength)
    best = strength.argmax(axis=-1)
    value = strength.max(axis=-1)  # (M, 4, P)
    contrast = _row_percentile(value.reshape(m, -1))
    ok = (value > _MIN_STEP) & (value > _EDGE_SHARE * contrast[:, None, None])
    points = base + offsets[i][best][..., None] * normal[:, :, None, :]
    out = np.full((m, 4, 2), np.nan)
    for q in np.flatnonzero((ok.sum(axis=2) >= _MIN_POINTS).all(axis=1)):
        lines = []
        for e in range(4):
            lines.append(_consensus_line(points[q, e][ok[q, e]]))
            if lines[-1] is None:
                break
        if lines[-1] is None:
            continue
        for j in range(4):  # corner j: where edge j-1 meets edge j
            (p0, d0), (p1, d1) = lines[j - 1], lines[j]
            denom = _cross(d0, d1)
            if abs(denom) > 1e-6:
                out[q, j] = p0 + _cross(p1 - p0, d1) / denom * d0
    far = np.abs(out - quads).max(axis=(1, 2)) > 2 * reach_px.max(axis=1)
    out[far] = np.nan
    return out


def _row_percentile(x: np.ndarray) -> np.ndarray:
    """Each row's ``_CONTRAST_PERCENTILE``-th percentile (np.percentile's linear one), by a
    partial sort: np.percentile's own costs ~0.1 ms a call, a good part of a pass."""
    n = x.shape[1]
    pos = _CONTRAST_PERCENTILE / 100 * (n - 1)
    lo = int(pos)
    hi = min(lo + 1, n - 1)
    part = np.sort(x, axis=1)  # the same order statistics; cheaper than np.partition's
    return part[:, lo] + (part[:, hi] - part[:, lo]) * (pos - lo)


def _consensus_line(points: np.ndarray):
    """(a point, a unit direction) of the line through the most of ``points`` (N, 2) within
    ``_INLIER_PX`` (every pair tried; its inliers then fitted by total least squares), or
    None when fewer than ``_MIN_POINTS`` agree."""
    if len(points) < _MIN_POINTS:
        return None
    a, b = np.triu_indices(len(points), 1)
    d = points[b] - points[a]
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(np.hypot(d[:, 0], d[:, 1]),
                                                             1e-9)[:, None]
    dist = np.abs(np.einsum("lk,lnk->ln", nrm, points[None] - points[a][:, None]))
    inside = dist <= _INLIER_PX
    score = inside.sum(axis=1) - (dist * inside).sum(axis=1) / (_INLIER_PX * len(points) + 1)
    use = points[inside[int(np.argmax(score))]]
    if len(use) < _MIN_POINTS:
        return None
    centre = use.mean(axis=0)
    _, _, vt = np.linalg.svd(use - centre)
    return centre, vt[0]


def _sigma(ok: np.ndarray, rss: np.ndarray, params, good: np.ndarray) -> np.ndarray:
    """Per quadrilateral: the corner sigma, px per axis, from its edges' residuals ``rss``
    (M, 4) over the points ``ok`` (M, 4, P), ``params`` per edge fitted. An edge line's
    offset at its ends (where the corners are) varies as ``s^2 (1/n + (t - mean t)^2 /
    S_tt)``; a corner's error along each image axis is (for a square seen square on) one of
    its two edges' offsets, so its variance per axis is their mean."""
    w = ok.astype(np.float64)
    n = w.sum(axis=2)
    dof = np.maximum(n.sum(axis=1) - 4 * np.reshape(params, -1), 1.0)
    # (M,) the edge points' scatter, pooled (np.nansum's sum, less its overhead)
    s2 = np.where(np.isnan(rss), 0.0, rss).sum(axis=1) / dof
    # (NaN where an edge has no points: the caller silences the warnings)
    mean_t = (w @ _ALONG) / n
    stt = np.einsum("mep,mep->me", w, (_ALONG - mean_t[..., None]) ** 2)
    ends = 1 / n + ((mean_t**2 + (1 - mean_t) ** 2) / 2) / stt  # (M, 4)
    sigma = np.sqrt(s2 * (ends.sum(axis=1) / 4))  # np.mean's sum and division, less its overhead
    return np.where(good & np.isfinite(sigma), sigma, np.nan)


def _undistorted_corners(camera, points_px: np.ndarray, ok: np.ndarray):
    """Corners (M, 4, 2) in pixels where straight lines through the undistorted edge points
    (M, 4, P, 2) meet, and each line's sum of squared residuals (M, 4), ~px^2; ``ok`` (M, 4,
    P) the points measured. Each line is the weighted total least-squares fit: through the
    points' centroid along their principal direction."""
    m = len(points_px)
    # only the points measured (the others weigh nothing; undistorting one is ~3 us)
    measured = ok.reshape(-1)
    xy = np.zeros((len(measured), 2))
    if measured.any():
        xy[measured] = camera.undistort_points(points_px.reshape(-1, 2)[measured]) * camera.fx
    xy = xy.reshape(points_px.shape)
    w = ok.astype(np.float64)
    n = np.maximum(w.sum(axis=2), 1.0)[..., None]
    centre = np.einsum("mep,mepk->mek", w, xy) / n  # (M, 4, 2), ~pixel units
    d = (xy - centre[:, :, None, :]) * w[..., None]
    sxx = np.einsum("mep,mep->me", d[..., 0], d[..., 0])
    syy = np.einsum("mep,mep->me", d[..., 1], d[..., 1])
    sxy = np.einsum("mep,mep->me", d[..., 0], d[..., 1])
    angle = 0.5 * np.arctan2(2 * sxy, sxx - syy)
    cos, sin = np.cos(angle), np.sin(angle)  # each line's direction (M, 4)
    # the smaller eigenvalue of the scatter: the squared distances from the line
    rss = np.maximum((sxx + syy) / 2 - np.sqrt(((sxx - syy) / 2) ** 2 + sxy**2), 0.0)
    # corner i: where edge i-1 meets edge i
    p0, c0, s0 = centre[:, _PREV], cos[:, _PREV], sin[:, _PREV]
    pts = np.ones((m * 4, 3))  # the corners, normalised
    corner = pts[:, :2].reshape(m, 4, 2)
    rel = centre - p0  # (parallel lines: inf and NaN, checked below; the caller silences them)
    u = (rel[..., 0] * sin - rel[..., 1] * cos) / (c0 * sin - s0 * cos)
    corner[..., 0] = (p0[..., 0] + u * c0) / camera.fx
    corner[..., 1] = (p0[..., 1] + u * s0) / camera.fx
    finite = np.isfinite(pts).all(axis=1)
    if finite.all():
        return camera.project(pts).reshape(m, 4, 2), rss
    out = np.full((m * 4, 2), np.nan)
    if finite.any():
        out[finite] = camera.project(pts[finite])
    return out.reshape(m, 4, 2), rss


def _quadratic(w: np.ndarray, ws: np.ndarray):
    """Weighted least-squares alpha, beta, gamma of shift = alpha + beta t + gamma t^2."""
    powers = _ALONG[None, :] ** np.arange(5)[:, None]  # (5, P): t^0 .. t^4
    sums = w @ powers.T  # (..., 5)
    A = sums[..., _HANKEL]  # (..., 3, 3)
    b = ws @ powers[:3].T  # (..., 3)
    x = np.linalg.solve(A, b[..., None])[..., 0]
    return x[..., 0], x[..., 1], x[..., 2]


def _samples(base: np.ndarray, offsets_col: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Sample points (M, 4, P, K, 2), float32: each edge's points ``base`` (M, 4, P, 2) moved
    along its ``normal`` (M, 4, 2) by each of ``offsets_col`` (K, 1) px (x and y in one
    array: half the NumPy calls of two)."""
    return (base[..., None, :] + offsets_col * normal[:, :, None, None, :]).astype(np.float32)


def _bilinear(gray: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Grey levels (float32) at sub-pixel points ``xy`` (..., 2) (float32, clipped in place to
    the image). cv2.remap costs ~60 us a call, more than this for a frame's few thousand
    points."""
    h, w = gray.shape
    # np.clip's own overhead: ~10 us; the bounds are float32 as a Python float's would be
    np.minimum(np.maximum(xy, 0, out=xy), np.array([w - 1.001, h - 1.001], np.float32), out=xy)
    corner = np.floor(xy)
    frac = xy - corner
    ij = corner.astype(np.intp)
    i = ij[..., 1] * w + ij[..., 0]
    fx, fy = frac[..., 0], frac[..., 1]
    flat = np.ascontiguousarray(gray).reshape(-1)
    a, b = flat.take(i).astype(np.float32), flat.take(i + 1).astype(np.float32)
    c, d = flat.take(i + w).astype(np.float32), flat.take(i + w + 1).astype(np.float32)
    top = a + (b - a) * fx
    return top + (c + (d - c) * fx - top) * fy


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


_HANKEL = np.add.outer(np.arange(3), np.arange(3))
_NEXT = np.array([1, 2, 3, 0])
_PREV = np.array([3, 0, 1, 2])
_FLIP = np.array([1.0, -1.0])
_ALONG_COL = _ALONG[:, None]
_OFFSETS_COL = _OFFSETS[:, None]
_ALONG_SQ = _ALONG**2
_ABS_MIDS = np.abs(_MIDS).astype(np.float32)
_MIDS32 = _MIDS.astype(np.float32)
_HI = np.minimum(np.arange(len(_MIDS)) + _MATCH + 1, len(_MIDS))  # the matched filter's ends
_LO = np.maximum(np.arange(len(_MIDS)) - _MATCH, 0)


def _window_tables():
    """Per reach in quarter pixels (0..4 MAX_REACH_PX, then NaN: nothing in the window) and
    side (dark inside, light): which steps lie in the window, their signs (float32) and the
    weights of the grey levels outside the initial line less those inside it (float32): all
    the window's reach changes, at its quarter pixels (the steps' mid-points lie on odd
    quarters, the samples on halves)."""
    reach = np.append(np.arange(_NAN_ROW) / 4, np.nan).astype(np.float32)[:, None]
    in_window = _ABS_MIDS <= reach
    outside = (_OFFSETS > 0) & (_OFFSETS <= reach)
    inside = (_OFFSETS < 0) & (_OFFSETS >= -reach)
    halves = (outside / np.maximum(outside.sum(axis=1, keepdims=True), 1)
              - inside / np.maximum(inside.sum(axis=1, keepdims=True), 1))
    sign = np.array([1.0, -1.0])[:, None]
    return (in_window, (in_window[:, None] * sign).astype(np.float32),
            (halves[:, None] * sign).astype(np.float32))


_NAN_ROW = int(4 * MAX_REACH_PX) + 1  # the tables' row for a NaN reach
_IN_WINDOW, _WINDOW, _HALVES = _window_tables()
