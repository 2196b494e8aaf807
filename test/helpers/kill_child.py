"""Child for the SIGKILL test: writes a bag, reports each flushed chunk, then waits to be killed."""

import sys
import time

from residual_estimator_ros.record import BagWriter

from helpers import msgs

bag = sys.argv[1]
zstd = len(sys.argv) > 2 and sys.argv[2] == "zstd"
w = BagWriter(bag, chunk_bytes=1 << 30, chunk_interval_s=0.0, zstd=zstd)  # flush only when tick() is called
w.add_topic("/rgf/pressure", msgs.PRESSURE_T)
w.add_topic("/rgf/averages", msgs.AVERAGES_T)
t = 1_000_000_000
for flush in range(3):
    for c in range(10):
        w.write("/rgf/pressure", msgs.pressure_cdr(flush * 10 + c, 1), t, t)
        w.write("/rgf/averages", msgs.averages_cdr(flush * 10 + c), t + 1, t + 1)
        t += 85_000_000
    w.tick()
    print(f"flushed {w.stats.messages}", flush=True)
for c in range(7):  # the open chunk: lost on SIGKILL
    w.write("/rgf/pressure", msgs.pressure_cdr(100 + c, 1), t, t)
    t += 1000
print("ready", flush=True)
time.sleep(600)
