"""Publish the suite's topics at ``--rate`` Hz plus a synthetic JointState load at
``--load-rate`` Hz on ``load/joint_states`` for ``--duration`` s, then print the published
counts as one JSON line. Paced runs publish exactly round(duration * rate) messages per topic,
on schedule (catching up if late), so the counts do not depend on the machine's load. Waits
(bounded) until every publisher has ``--wait-subs`` subscriptions, so the counts can be
compared with what a recorder wrote. ``--flat-out`` publishes the load as fast as possible for
``--duration`` s instead of at a rate."""
from __future__ import annotations

import argparse
import json
import math
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--duration', type=float, default=5.0)
    ap.add_argument('--rate', type=float, default=100.0)
    ap.add_argument('--load-rate', type=float, default=1000.0)
    ap.add_argument('--flat-out', action='store_true')
    ap.add_argument('--wait-subs', type=int, default=1)
    ap.add_argument('--wait-timeout', type=float, default=20.0)
    ap.add_argument('--targets', type=int, default=3)
    a = ap.parse_args(argv)

    import rclpy
    from geometry_msgs.msg import Point, PointStamped, Pose, PoseArray
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from arm_selforg.graph import internals
    from arm_selforg.graph import topics as T
    rclpy.init()
    node = rclpy.create_node('load_publisher')
    q = QoSProfile(depth=1000)
    pubs = {
        T.TOPIC_JOINT_STATES: node.create_publisher(JointState, T.TOPIC_JOINT_STATES, q),
        T.TOPIC_HAND: node.create_publisher(PointStamped, T.TOPIC_HAND, q),
        T.TOPIC_INTERNALS: node.create_publisher(Float64MultiArray, T.TOPIC_INTERNALS, q),
        T.TOPIC_TARGETS: node.create_publisher(PoseArray, T.TOPIC_TARGETS, q),
        T.TOPIC_COMMANDS: node.create_publisher(Float64MultiArray, T.TOPIC_COMMANDS, q),
    }
    load = node.create_publisher(JointState, 'load/joint_states', q)
    every = list(pubs.values()) + [load]
    deadline = time.monotonic() + a.wait_timeout
    while time.monotonic() < deadline and any(
            p.get_subscription_count() < a.wait_subs for p in every):
        time.sleep(0.05)
    if any(p.get_subscription_count() < a.wait_subs for p in every):
        print(json.dumps({'error': 'subscribers did not appear'}), flush=True)
        return 1
    time.sleep(1.0)                       # let discovery settle on both sides
    counts = {p.topic_name: 0 for p in every}
    labels = internals.labels(('f0',), a.targets)
    js = JointState(name=list(T.JOINT_NAMES), position=[0.0, 1.0], velocity=[0.0, 0.0])
    big = JointState(name=[f'j{i}' for i in range(12)], position=[0.0] * 12,
                     velocity=[0.0] * 12, effort=[0.0] * 12)
    k_end = round(a.duration * a.rate)            # suite messages per topic
    n_end = None if a.flat_out else round(a.duration * a.load_rate)
    t0 = time.monotonic()
    k = n = 0
    while True:
        now = time.monotonic() - t0
        if (now >= a.duration if n_end is None else k >= k_end and n >= n_end):
            break
        while k < k_end and k / a.rate <= now:    # suite topics, catching up if late
            t = k / a.rate
            stamp = node.get_clock().now().to_msg()
            js.header.stamp = stamp
            js.position = [math.sin(t), 1.0 + math.cos(t)]
            js.velocity = [math.cos(t), -math.sin(t)]
            pubs[T.TOPIC_JOINT_STATES].publish(js)
            pubs[T.TOPIC_HAND].publish(PointStamped(point=Point(x=math.cos(t), y=math.sin(t))))
            msg = Float64MultiArray(data=internals.encode(t, k, 1.0, -0.1, 0.01, 0.85, 0.1, 0,
                                                          (0.0,), [0.5] * a.targets,
                                                          f_limit=-71.4,
                                                          hand=(0.0, 0.0, 0.0)))
            msg.layout.dim = [MultiArrayDimension(label=','.join(labels), size=len(labels),
                                                  stride=len(labels))]
            pubs[T.TOPIC_INTERNALS].publish(msg)
            pubs[T.TOPIC_TARGETS].publish(PoseArray(poses=[Pose()] * a.targets))
            pubs[T.TOPIC_COMMANDS].publish(Float64MultiArray(data=[0.1, -0.1]))
            for name in pubs:
                counts[pubs[name].topic_name] += 1
            k += 1
        if a.flat_out:
            for _ in range(100):
                big.header.stamp = node.get_clock().now().to_msg()
                load.publish(big)
                n += 1
        else:
            while n < n_end and n / a.load_rate <= now:
                big.header.stamp = node.get_clock().now().to_msg()
                load.publish(big)
                n += 1
            due = [i / r for i, end, r in ((n, n_end, a.load_rate), (k, k_end, a.rate))
                   if i < end]
            time.sleep(max(0.0, min(due, default=0.0) - (time.monotonic() - t0)))
    counts[load.topic_name] = n
    elapsed = time.monotonic() - t0
    time.sleep(1.0)                       # reliable delivery of the tail
    print(json.dumps({'published': counts, 'elapsed_s': elapsed}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
