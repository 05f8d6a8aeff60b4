"""gimbal_ros.runtime.apply_sched_slice: a short fair-scheduler slice on every thread (no
privilege needed).

Each case runs in a child process, so that the slice of the test process itself is never
changed. No DDS: the node is a stand-in with a logger.
"""
import json
import re
import subprocess
import sys

import pytest

CHILD = '''
import json, sys, threading
from gimbal_ros.runtime import apply_sched_slice, thread_slice_ns

class Log:
    def __init__(self):
        self.lines = []
    def info(self, m):
        self.lines.append(['info', m])
    def warning(self, m):
        self.lines.append(['warning', m])

class StandIn:
    def __init__(self):
        self.log = Log()
    def get_logger(self):
        return self.log

stop = threading.Event()
before = threading.Thread(target=stop.wait)
before.start()
node = StandIn()
default = thread_slice_ns(threading.get_native_id())
ok = apply_sched_slice(node, float(sys.argv[1]))
seen = {}
later = threading.Thread(
    target=lambda: seen.update(later=thread_slice_ns(threading.get_native_id())))
later.start()
later.join()
result = {'ok': ok, 'default': default, 'main': thread_slice_ns(threading.get_native_id()),
          'before': thread_slice_ns(before.native_id), 'later': seen['later'],
          'log': node.log.lines}
stop.set()
before.join()
print(json.dumps(result))
'''


def run_child(slice_us: float) -> dict:
    proc = subprocess.run([sys.executable, '-c', CHILD, str(slice_us)], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize('slice_us, expected_ns', [
    (100.0, 100_000), (250.0, 250_000),
    (10.0, 100_000),        # under the kernel's shortest: raised to it
    (100_000.0, 100_000_000)])
def test_every_thread_gets_the_slice_and_threads_started_later_inherit_it(slice_us,
                                                                          expected_ns):
    r = run_child(slice_us)
    if r['default'] is None:  # a kernel that reports no slices (before Linux 6.12)
        assert not r['ok'] and r['log'][0][0] == 'warning', r
        return
    assert r['ok'], r
    assert r['main'] == r['before'] == r['later'] == expected_ns, r
    # Every thread: the two above and any that the imports started (a BLAS pool).
    [(level, line)] = r['log']
    assert level == 'info' and re.fullmatch(
        rf'scheduling slice {expected_ns / 1e3:g} us on (\d+) of \1 threads', line), r


def test_zero_leaves_the_kernels_slice():
    r = run_child(0.0)
    assert not r['ok'] and r['log'] == [], r
    assert r['main'] == r['before'] == r['later'] == r['default'], r
