"""Outlines as the camera sees them: the edge subdivision a warped scene is drawn through."""

import numpy as np

from vlcli.synth.outline import _subdivide


def polygons():
    rng = np.random.default_rng(5)
    out = [rng.normal(0, s, (n, 2)) for s, n in ((0.3, 4), (0.002, 7), (0.05, 12), (1.0, 3))]
    out.append(np.array([[-0.0, 0.0], [0.001, -0.0], [0.0, 0.001]]))  # no edge to cut
    return out


def test_subdivide_cuts_each_edge_into_equal_pieces_no_longer_than_the_step():
    step = 0.005
    polys = polygons()
    points, sizes = _subdivide(polys, step)
    assert sizes.sum() == len(points)
    for poly, piece in zip(polys, np.split(points, np.cumsum(sizes)[:-1])):
        nxt = np.roll(poly, -1, axis=0)
        n = np.maximum(1, np.ceil(np.hypot(*(nxt - poly).T) / step)).astype(int)
        assert len(piece) == n.sum()
        starts = np.cumsum(n) - n
        assert np.array_equal(piece[starts], poly)  # every vertex kept, in order
        for a, b, k, s in zip(poly, nxt, n, starts):
            run = np.vstack([piece[s:s + k], b])
            lengths = np.hypot(*np.diff(run, axis=0).T)
            np.testing.assert_allclose(lengths, np.hypot(*(b - a)) / k, rtol=1e-9, atol=1e-15)
            assert lengths.max() <= step * (1 + 1e-9)


def test_subdivide_all_at_once_is_each_polygon_alone_bit_for_bit():
    polys = polygons()
    points, sizes = _subdivide(polys, 0.005)
    alone = [_subdivide([p], 0.005) for p in polys]
    assert points.tobytes() == np.concatenate([a for a, _ in alone]).tobytes()
    assert list(sizes) == [int(s[0]) for _, s in alone]
    # a polygon with no edge to cut keeps its very bits (-0.0 included)
    assert alone[-1][0].tobytes() == polys[-1].tobytes()
