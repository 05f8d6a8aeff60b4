"""The collector's pauses as the nodes report them, and the heap freeze that keeps them short
(gimbal_ros.gc_pauses, gimbal_ros.runtime.freeze_heap): no DDS."""
import gc
import weakref

import pytest

from gimbal_ros.gc_pauses import GcPauses
from gimbal_ros.runtime import freeze_heap


class Node:  # a cycle: only the cyclic collector frees it
    def __init__(self):
        self.me = self


@pytest.fixture
def pauses():
    monitor = GcPauses(long_pause_s=1e-9).install()
    yield monitor
    monitor.uninstall()


def test_each_collection_is_counted_by_generation_and_timed(pauses):
    gc.collect(0)
    gc.collect(1)
    gc.collect(2)
    assert pauses.collections[0] >= 1 and pauses.collections[1] >= 1
    assert pauses.collections[2] >= 1
    n = sum(pauses.collections)
    assert pauses.long_pauses == n  # every pause is >= 1 ns
    assert 0 < pauses.max_s <= pauses.long_total_s
    values = pauses.values()
    assert values['gc_collections'] == '/'.join(map(str, pauses.collections))
    assert values['gc_pauses_over_1ms'] == n
    assert float(values['gc_pause_max_ms']) == pytest.approx(1e3 * pauses.max_s, abs=1e-3)


def test_short_pauses_are_not_long():
    monitor = GcPauses(long_pause_s=10.0).install()
    try:
        gc.collect()
    finally:
        monitor.uninstall()
    assert monitor.collections[2] == 1 and monitor.long_pauses == 0
    gc.collect()
    assert monitor.collections[2] == 1  # uninstalled: no longer counted


@pytest.mark.parametrize('bad', [0.0, -1e-3, float('nan')])
def test_bad_threshold_is_refused(bad):
    with pytest.raises(ValueError, match='long_pause_s'):
        GcPauses(long_pause_s=bad)


def test_freeze_heap_frees_garbage_then_puts_the_live_heap_out_of_reach():
    live = Node()
    garbage = Node()
    garbage_ref = weakref.ref(garbage)
    del garbage
    try:
        frozen = freeze_heap()
        assert frozen == gc.get_freeze_count() > 1000
        tracked = {id(o) for o in gc.get_objects()}
        assert id(live) not in tracked  # frozen: no collection scans it
        assert garbage_ref() is None  # collected before the freeze, not frozen
        new = Node()
        assert id(new) in {id(o) for o in gc.get_objects()}  # later objects are collected
    finally:
        gc.unfreeze()
    assert id(live) in {id(o) for o in gc.get_objects()}


def test_the_report_says_what_was_frozen_without_walking_the_frozen_heap(monkeypatch):
    """``gc.get_freeze_count()`` walks the frozen objects (0.5 ms for 150 000): the report, sent
    with every node's diagnostics, carries the count its freeze returned instead."""
    monitor = GcPauses()
    assert monitor.values()['gc_frozen_objects'] == 0  # nothing frozen yet
    monitor.frozen_objects = 151_234
    monkeypatch.setattr(gc, 'get_freeze_count', lambda: pytest.fail('walked the frozen heap'))
    assert monitor.values()['gc_frozen_objects'] == 151_234
