"""The simulator's preview buffer (no processes): exact grid hits, interpolation, waiting."""
import numpy as np

from rpr_flex_ros.nodes.preview import Preview

NS = 1_000_000_000


def quintic(t):
    """A drive whose pos/vel/acc the quintic Hermite interpolant must reproduce exactly."""
    c = np.array([0.1, -0.3, 2.0, 5.0, -7.0, 11.0])
    k = np.arange(6)
    pos = np.polyval(c[::-1], t)
    vel = np.polyval((c[1:] * k[1:])[::-1], t)
    acc = np.polyval((c[2:] * k[2:] * (k[2:] - 1))[::-1], t)
    return np.stack([pos, vel, acc])


def filled(times_ns):
    preview = Preview()
    s = quintic(np.asarray(times_ns) / NS)
    three = lambda a: np.repeat(a[:, None], 3, 1)
    preview.add(times_ns, three(s[0]), three(s[1]), three(s[2]))
    return preview


def test_grid_point_is_returned_unchanged():
    times = [0, 1_000_000, 2_000_000]
    pos, vel, acc = filled(times).wait(1_000_000, 0.0)
    assert np.array_equal(pos, np.full(3, quintic(0.001)[0]))  # bit for bit


def test_between_points_the_quintic_is_reproduced():
    # Hermite data of a quintic determine it: the interpolant equals it to rounding.
    preview = filled([0, 10_000_000])
    pos, vel, acc = preview.wait(3_300_000, 0.0)
    want = quintic(0.0033)
    assert np.allclose([pos[0], vel[0], acc[0]], want, rtol=1e-12, atol=1e-12)


def test_beyond_the_preview_it_waits_and_gives_none():
    preview = filled([0, 1_000_000])
    assert preview.wait(2_000_000, 0.01) is None
    assert preview.span_ns() == (0, 1_000_000)


def test_discard_keeps_the_point_needed_for_interpolation():
    preview = filled([0, 1_000_000, 2_000_000, 3_000_000])
    preview.discard_before(2_500_000)
    assert preview.span_ns() == (2_000_000, 3_000_000)
    assert preview.wait(2_500_000, 0.0) is not None


def test_no_interpolation_across_a_gap_between_two_previews():
    # A stale preview for later times arriving after a reset must not bridge the gap to the
    # new one: between the two spans the time is not covered (the simulator waits).
    preview = filled([0, 1_000_000])
    s = quintic(np.array([50e-3, 51e-3]))
    three = lambda a: np.repeat(a[:, None], 3, 1)
    preview.add([50_000_000, 51_000_000], three(s[0]), three(s[1]), three(s[2]))
    assert preview.wait(10_000_000, 0.0) is None
    assert preview.wait(50_500_000, 0.0) is not None


def test_restore_gives_back_what_was_held_at_the_snapshot():
    preview = filled([0, 1_000_000, 2_000_000])
    held = preview.snapshot()
    preview.discard_before(2_000_000)
    assert preview.wait(0, 0.0) is None
    preview.restore(held)
    assert np.array_equal(preview.wait(0, 0.0)[0], np.full(3, quintic(0.0)[0]))
