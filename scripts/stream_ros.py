#!/usr/bin/env python3
"""Plays a folder of stereo frames (MiddEval3 layout: FRAME/im0.png, im1.png, disp0GT.pfm, as
`mlg_stereo scenes --frames N` writes them) to a running stereo_depth node at a given rate, as a camera
driver would, and reports what came back on <camera>/disparity: output rate, latency (arrival of the output
minus the input stamp, which is the publication time) and bad-2 against the ground truth (holes as errors),
over every ground-truth pixel and over those whose match lies inside the right image (the node leaves the others
without disparity; `mlg_stereo stream` scores its guess there).

usage: stream_ros.py ROOT [--rate 10] [--camera stereo] [--fx 500] [--baseline 0.12] [--settle 15]
(scripts/stream_ros.sh starts the node with stereo_depth.launch and runs this.)
"""
import argparse
import os
import sys
import threading
import time

import cv2
import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo, Image
from diagnostic_msgs.msg import DiagnosticArray
from stereo_msgs.msg import DisparityImage

from pfm import read_pfm


def image_msg(array, stamp, frame):
    msg = Image()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.height, msg.width = array.shape[:2]
    msg.encoding, msg.step = ('bgr8', array.shape[1] * 3) if array.ndim == 3 else ('mono8', array.shape[1])
    msg.data = np.ascontiguousarray(array).tobytes()
    return msg


def info_msg(width, height, fx, baseline, stamp, frame, right):
    msg = CameraInfo()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.width, msg.height = width, height
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    msg.K = [fx, 0, cx, 0, fx, cy, 0, 0, 1]
    msg.R = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    msg.P = [fx, 0, cx, -fx * baseline if right else 0.0, 0, fx, cy, 0, 0, 0, 1, 0]
    msg.distortion_model = 'plumb_bob'
    msg.D = [0.0] * 5
    return msg


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('root')
    p.add_argument('--rate', type=float, default=10.0)
    p.add_argument('--camera', default='stereo')
    p.add_argument('--fx', type=float, default=500.0)
    p.add_argument('--baseline', type=float, default=0.12)
    p.add_argument('--settle', type=float, default=15.0, help='seconds to wait for the node to subscribe')
    a = p.parse_args(rospy.myargv()[1:])
    frames = sorted(d for d in os.listdir(a.root) if os.path.isfile(os.path.join(a.root, d, 'im0.png')))
    if not frames:
        sys.exit('stream_ros.py: no FRAME/im0.png under %s' % a.root)
    pairs = [(cv2.imread(os.path.join(a.root, f, 'im0.png')), cv2.imread(os.path.join(a.root, f, 'im1.png'))) for f in frames]
    truth = [read_pfm(os.path.join(a.root, f, 'disp0GT.pfm')) if os.path.exists(os.path.join(a.root, f, 'disp0GT.pfm'))
             else None for f in frames]
    rospy.init_node('stream_player', anonymous=True)
    ns = '/' + a.camera.strip('/')
    pubs = [rospy.Publisher(ns + t, m, queue_size=5) for t, m in
            (('/left/image_rect', Image), ('/left/camera_info', CameraInfo), ('/right/image_rect', Image),
             ('/right/camera_info', CameraInfo))]
    received, lock = {}, threading.Lock()

    def on_disparity(msg):
        with lock:
            received[msg.header.stamp.to_nsec()] = (time.time(), msg)

    rospy.Subscriber(ns + '/disparity', DisparityImage, on_disparity, queue_size=20, buff_size=1 << 26)
    stages = {}  # the node's last 'latency <stage> (ms)' values (running means), from its diagnostics

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name.endswith(': stereo_depth'):
                with lock:
                    for kv in status.values:
                        if kv.key.startswith('latency ') and kv.key.endswith(' (ms)'):
                            stages[kv.key[len('latency '):-len(' (ms)')]] = kv.value

    rospy.Subscriber('/diagnostics', DiagnosticArray, on_diagnostics, queue_size=5)
    deadline = time.time() + a.settle
    while time.time() < deadline and not all(pub.get_num_connections() > 0 for pub in pubs):
        time.sleep(0.1)
    time.sleep(2.0)  # the node's first frames pay its warm-up
    h, w = pairs[0][0].shape[:2]
    start = time.time()
    sent = {}
    for i, (left, right) in enumerate(pairs):
        target = start + i / a.rate
        time.sleep(max(0.0, target - time.time()))
        stamp = rospy.Time.from_sec(time.time())
        sent[stamp.to_nsec()] = i
        pubs[1].publish(info_msg(w, h, a.fx, a.baseline, stamp, 'stereo_left_optical', False))
        pubs[3].publish(info_msg(w, h, a.fx, a.baseline, stamp, 'stereo_right_optical', True))
        pubs[0].publish(image_msg(left, stamp, 'stereo_left_optical'))
        pubs[2].publish(image_msg(right, stamp, 'stereo_left_optical'))
    duration = len(pairs) / a.rate
    time.sleep(3.0)  # the last frame in progress
    with lock:
        outs = sorted((k, v) for k, v in received.items() if k in sent)
    latencies = [1000.0 * (arrival - k * 1e-9) for k, (arrival, _) in outs]
    bad2, bad2_inside = [], []
    for k, (_, msg) in outs:
        gt = truth[sent[k]]
        if gt is None:
            continue
        d = np.frombuffer(msg.image.data, dtype=np.float32).reshape(msg.image.height, msg.image.width)
        known = np.isfinite(gt)
        bad = ~(np.abs(d - gt) <= 2.0)  # a hole (NaN, or the message's invalid value) counts as an error
        bad2.append(100.0 * np.mean(bad[known]))
        # The node leaves pixels whose match lies outside the right image (x - d < 0) without disparity (docs/ros.md,
        # Geometry); `mlg_stereo stream` and `eval` score the matcher's guess there. This figure leaves them out.
        inside = known & (np.arange(gt.shape[1])[None, :] - np.where(known, gt, 0.0) >= 0.0)
        bad2_inside.append(100.0 * np.mean(bad[inside]) if inside.any() else float('nan'))
    print('frames sent %d at %.1f Hz, outputs %d: %.2f Hz; latency p50 %.0f / p90 %.0f / max %.0f ms; bad-2 mean %s'
          ' (%s where the match lies inside the right image)' % (
              len(pairs), a.rate, len(outs), len(outs) / duration,
              np.percentile(latencies, 50) if latencies else float('nan'),
              np.percentile(latencies, 90) if latencies else float('nan'),
              max(latencies) if latencies else float('nan'),
              ('%.2f %%' % np.mean(bad2)) if bad2 else '-',
              ('%.2f %%' % np.nanmean(bad2_inside)) if bad2 else '-'))
    with lock:
        if stages:
            print('node stages, ms (running means of its diagnostics): ' +
                  ', '.join('%s %s' % kv for kv in sorted(stages.items())))


if __name__ == '__main__':
    main()
