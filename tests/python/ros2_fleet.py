"""A fleet of simulated differential-drive robots on ROS 2, through zenoh-ros2-sdk (an
rmw_zenoh-compatible client we did not write): each robot subscribes
`/<name>/cmd_vel` (geometry_msgs/msg/Twist), drives the exact unicycle arc of its newest
command at `--rate` Hz, and publishes its pose on `/<name>/pose`
(geometry_msgs/msg/PoseStamped) at the same rate, as a mocap system would.

The SDK's message definitions are the ones in tests/python/ros2_msgs (it cannot download
any here). Once the first Twist arrives the world's node is up: the SDK's own discovery
(rmw_zenoh liveliness tokens) is asked, on a thread of its own, what it knows of every
robot's topics.

`--silence NAME --silence-after S`: robot NAME stops publishing its pose S seconds after
its first Twist (it keeps listening), to be stopped by the world.

Prints `fleet ready` once its endpoints are declared and `driving` at the first Twist.
Runs until its standard input closes, then writes `--out` (JSON): per robot the Twists it
got (count, last, how many were zero after its silence began) and the discovery results.
"""

import argparse
import json
import math
import os
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
MSGS = os.path.join(HERE, "ros2_msgs")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True, help="the Zenoh router's port")
    ap.add_argument("--robots", required=True, help='JSON [[name, x, y, yaw], ..]')
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--silence", default=None)
    ap.add_argument("--silence-after", type=float, default=1.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    # The registry is a singleton: point it at our definitions before anything loads one.
    from zenoh_ros2_sdk import get_registry
    get_registry(MSGS)
    from zenoh_ros2_sdk import ROS2Publisher, ROS2Subscriber, get_message_class, get_topic_info

    robots = [Robot(*r) for r in json.loads(a.robots)]
    lock = threading.Lock()
    first_twist = threading.Event()
    for r in robots:
        def on_twist(msg, r=r):
            with lock:
                r.take(msg.linear.x, msg.linear.y, msg.angular.z)
            first_twist.set()
        r.sub = ROS2Subscriber(topic=f"/{r.name}/cmd_vel", msg_type="geometry_msgs/msg/Twist",
                               callback=on_twist, node_name=f"{r.name}_base",
                               router_port=a.port)
        r.pub = ROS2Publisher(topic=f"/{r.name}/pose", msg_type="geometry_msgs/msg/PoseStamped",
                              node_name=f"{r.name}_mocap", router_port=a.port)
    Header = get_message_class("std_msgs/msg/Header")
    Time = get_message_class("builtin_interfaces/msg/Time")
    Pose = get_message_class("geometry_msgs/msg/Pose")
    Point = get_message_class("geometry_msgs/msg/Point")
    Quaternion = get_message_class("geometry_msgs/msg/Quaternion")
    print("fleet ready", flush=True)

    stop = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
    discovery = {}
    asking = threading.Thread(
        target=lambda: discovery.update(discover(robots, a.port, get_topic_info)), daemon=True)
    period = 1.0 / a.rate
    t_first = None
    next_t = time.monotonic()
    while not stop.is_set():
        now = time.monotonic()
        if t_first is None and first_twist.is_set():
            # Asked aside: the robots keep driving and publishing meanwhile.
            t_first = now
            asking.start()
            print("driving", flush=True)
        with lock:
            for r in robots:
                r.drive(period)
        stamp = time.time()
        for r in robots:
            silent = r.name == a.silence and t_first is not None and now - t_first >= a.silence_after
            if silent and not r.silenced:
                with lock:
                    r.silenced = True
            if silent:
                continue
            sec = int(stamp)
            r.pub.publish(
                header=Header(stamp=Time(sec=sec, nanosec=int((stamp - sec) * 1e9)), frame_id="map"),
                pose=Pose(position=Point(x=r.x, y=r.y, z=0.0),
                          orientation=Quaternion(x=0.0, y=0.0, z=math.sin(r.yaw / 2), w=math.cos(r.yaw / 2))),
            )
        next_t += period
        time.sleep(max(0.0, next_t - time.monotonic()))

    if asking.is_alive() or t_first is not None:
        asking.join(timeout=30)
    with lock:
        record = {"robots": {r.name: r.record() for r in robots}, "discovery": discovery}
    with open(a.out, "w") as f:
        json.dump(record, f, indent=1)
    for r in robots:
        r.sub.close()
        r.pub.close()
    os._exit(0)


def discover(robots, port, get_topic_info):
    """What the SDK's discovery tells of each robot's two topics, as `ros2 topic info -v`,
    asked again (up to 5 times) while it does not list the world's endpoint: a liveliness
    query may end before every token has answered. With the hashes the SDK computed for its
    own endpoints from the message definitions."""
    out = {}
    for r in robots:
        for topic, own in ((f"/{r.name}/cmd_vel", r.sub), (f"/{r.name}/pose", r.pub)):
            for _ in range(5):
                info = get_topic_info(topic, router_port=port, timeout=2.0, verbose=True)
                ends = [] if info is None else info.publishers + info.subscribers
                if any(e.node_name.lstrip("/") == "enclose_world" for e in ends):
                    break
            out[topic] = None if info is None else {
                "types": info.topic_types,
                "publishers": [vars(e) for e in info.publishers],
                "subscribers": [vars(e) for e in info.subscribers],
                "sdk_hash": own.type_hash,
            }
    return out


class Robot:
    """A differential-drive robot: its axle centre, heading and newest command."""

    def __init__(self, name, x, y, yaw):
        self.name, self.x, self.y, self.yaw = name, x, y, yaw
        self.v = self.vy = self.omega = 0.0
        self.twists = 0
        self.silenced = False
        self.zero_after_silence = 0
        self.twists_after_silence = 0

    def take(self, v, vy, omega):
        self.v, self.vy, self.omega = v, vy, omega
        self.twists += 1
        if self.silenced:
            self.twists_after_silence += 1
            if v == 0.0 and vy == 0.0 and omega == 0.0:
                self.zero_after_silence += 1

    def drive(self, dt):
        """The exact arc of (v, omega) over dt (a straight line when omega is 0)."""
        phi = self.omega * dt
        if abs(phi) < 1e-9:
            a, b = dt, 0.0
        else:
            a, b = math.sin(phi) / self.omega, (1.0 - math.cos(phi)) / self.omega
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        self.x += self.v * (c * a - s * b)
        self.y += self.v * (s * a + c * b)
        self.yaw = math.atan2(math.sin(self.yaw + phi), math.cos(self.yaw + phi))

    def record(self):
        return {"twists": self.twists, "last": [self.v, self.vy, self.omega],
                "silenced": self.silenced, "twists_after_silence": self.twists_after_silence,
                "zero_after_silence": self.zero_after_silence}


if __name__ == "__main__":
    main()
