"""Writes a rosbag2-style MCAP command log with Python `mcap` +
`mcap-ros2-support` (an implementation independent of boomsim's recorder),
the way `ros2 bag record /boom/deploy_speed` would store a teleop session:
profile `ros2`, schema `std_msgs/msg/Float64` in `ros2msg`, CDR messages,
wall-clock log times, plus an unrelated topic.

    python3 python_command_log.py OUT.mcap

Prints the same command sequence as `simulate --command T=SPEED` arguments,
one per line, with T the log time offset to the first command (exact: the
offsets are whole nanoseconds that the decimal seconds round back to).
"""
import sys

from mcap_ros2.writer import Writer

# Offsets [ns] from the first command, and speeds [m/s]: some exactly at a
# 1 ms step start, some between steps, a repeated value, an over-limit one.
COMMANDS = [
    (0, 0.2),
    (250_000_000, 0.0),
    (400_000_001, -0.15),
    (400_500_000, -0.15),
    (650_999_999, 0.1),
    (700_000_000, 0.5),  # beyond deployment.max_speed = 0.2: clamped by the core
]
BASE = 1_734_000_000_123_456_789  # a wall-clock epoch time [ns]


def main(out):
    with open(out, "wb") as f:
        writer = Writer(f)
        speed = writer.register_msgdef("std_msgs/msg/Float64", "float64 data\n")
        log = writer.register_msgdef(
            "std_msgs/msg/String", "string data\n"
        )
        for i, (offset, v) in enumerate(COMMANDS):
            t = BASE + offset
            writer.write_message(
                topic="/boom/deploy_speed",
                schema=speed,
                message={"data": v},
                log_time=t,
                publish_time=t,
                sequence=i,
            )
            writer.write_message(
                topic="/teleop/log",
                schema=log,
                message={"data": f"command {i}: {v} m/s"},
                log_time=t + 1,
                publish_time=t + 1,
            )
        writer.finish()
    for offset, v in COMMANDS:
        print(f"--command={offset / 1e9!r}={v!r}")


if __name__ == "__main__":
    main(sys.argv[1])
