from avrd_common.cycle_gate import CycleGate


def test_runs_in_cycle_order_whatever_the_arrival_order():
    ran = []
    g = CycleGate({"a", "b"}, lambda k, inp: ran.append((k, inp["a"], inp["b"])))
    g.put("b", 1, "b1")
    g.put("a", 1, "a1")
    assert ran == []  # cycle 0 not complete yet
    g.put("a", 0, "a0")
    assert g.missing() == {"b"}
    g.put("b", 0, "b0")
    assert ran == [(0, "a0", "b0"), (1, "a1", "b1")]
    g.put("a", 0, "late")
    assert g.stale == 1 and g.next_cycle == 2
