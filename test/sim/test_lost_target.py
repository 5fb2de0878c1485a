from avrd_sim.core.lost_target import LostTargetMonitor


def test_lost_only_after_a_continuous_invalid_stretch_longer_than_the_limit():
    m = LostTargetMonitor(10.0)
    assert not m.update(0.0, True)
    assert not m.update(9.0, False)
    assert not m.update(10.0, False)
    assert m.update(10.5, False)
    m = LostTargetMonitor(10.0)
    assert not m.update(0.0, False) and not m.update(8.0, True) and not m.update(17.0, False)
    assert m.update(18.5, False)


def test_zero_limit_disables():
    m = LostTargetMonitor(0.0)
    assert not any(m.update(t, False) for t in range(0, 1000, 50))
