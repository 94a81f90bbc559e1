"""Test helper (subprocess): writes String messages forever until killed.

usage: crash_writer_script.py BAG_DIR FLUSH_PERIOD_S MAX_BAG_SIZE

Prints "WROTE <i> <time.monotonic()>" after message i has been handed to the writer.
"""

import sys
import time

from rclpy.serialization import serialize_message
from std_msgs.msg import String

from cdpr_stability.bag import BagWriter, qos_profile


def main() -> None:
    bag, period, max_size = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
    writer = BagWriter(bag, flush_period_s=period, max_bag_size=max_size, chunk_size=8 * 1024)
    writer.add_topic("/counter", "std_msgs/msg/String", [qos_profile()])
    i = 0
    while True:
        writer.write("/counter", serialize_message(String(data=f"{i:08d}" + "p" * 200)), time.time_ns())
        print(f"WROTE {i} {time.monotonic()}", flush=True)
        i += 1
        time.sleep(0.001)


if __name__ == "__main__":
    main()
