#!/usr/bin/python3
"""Bag replay: every synchronized pair yields outputs, restarts are survived, memory stays flat."""
import os
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

import cv2
import rosbag
import rosgraph
import rosnode
import rospy
import rostest
from sensor_msgs.msg import Image, PointCloud2
from stereo_msgs.msg import DisparityImage

try:
    from xmlrpc.client import ServerProxy
except ImportError:  # Python 2
    from xmlrpclib import ServerProxy

import stereo_test_utils as u

NS = '/stereo'
# calib.txt, P1_roi / P2_roi: the rectified, cropped pair.
F, CX, CY, BASELINE = 645.2401, 635.9587, 194.1291, 0.5707
FRAME = 'karlsruhe_left_optical'


def read_stamps(path, count):
    stamps = []
    with open(path) as f:
        for line in f:
            if line.strip():
                stamps.append(rospy.Time(nsecs=int(line.split()[0])))
            if len(stamps) == count:
                break
    return stamps


def build_bag(data_dir, count, path):
    stamps = read_stamps(os.path.join(data_dir, 'insdata.txt'), count)
    with rosbag.Bag(path, 'w') as bag:
        for i, stamp in enumerate(stamps):
            left = cv2.imread(os.path.join(data_dir, 'I1_%06d.png' % i), cv2.IMREAD_GRAYSCALE)
            right = cv2.imread(os.path.join(data_dir, 'I2_%06d.png' % i), cv2.IMREAD_GRAYSCALE)
            h, w = left.shape
            msgs = {
                '/stereo/left/image_rect': u.image_msg(left, 'mono8', stamp, FRAME),
                '/stereo/right/image_rect': u.image_msg(right, 'mono8', stamp, FRAME),
                '/stereo/left/camera_info': u.info_msg(w, h, F, CX, CY, 0.0, stamp, FRAME),
                '/stereo/right/camera_info': u.info_msg(w, h, F, CX, CY, -F * BASELINE, stamp, FRAME),
            }
            for topic, msg in msgs.items():
                bag.write(topic, msg, stamp)
    return stamps


def node_pid(name):
    api = rosnode.get_api_uri(rosgraph.Master('/bag_replay_test'), name)
    return ServerProxy(api).getPid('/bag_replay_test')[2]


def rss_kib(pid):
    with open('/proc/%d/status' % pid) as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return 0


class BagReplay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('bag_replay_test')
        cls.data_dir = rospy.get_param('~data_dir')
        cls.rate = rospy.get_param('~rate', 0.25)
        if not os.path.isdir(cls.data_dir):
            return
        cls.bag_dir = tempfile.mkdtemp(prefix='mlg_bag_')
        cls.bag = os.path.join(cls.bag_dir, 'karlsruhe.bag')
        cls.stamps = set(build_bag(cls.data_dir, rospy.get_param('~pairs', 16), cls.bag))

    @classmethod
    def tearDownClass(cls):
        # The bag (tens of MB) is this run's alone: leave nothing in the temporary folder.
        if getattr(cls, 'bag_dir', None):
            shutil.rmtree(cls.bag_dir, ignore_errors=True)

    def setUp(self):
        if not os.path.isdir(self.data_dir):
            self.skipTest('%s is absent: bag replay test skipped' % self.data_dir)

    def play(self, stop_after=None):
        """One pass of rosbag play --clock; stop_after: seconds after which it is interrupted."""
        # -d: rosbag play publishes right after advertising; give the node time to connect first.
        proc = subprocess.Popen(['rosbag', 'play', '--clock', '-q', '-d', '2', '-r', str(self.rate), self.bag],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if stop_after is None:
            self.assertEqual(proc.wait(timeout=180), 0)
        else:
            time.sleep(stop_after)
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
        time.sleep(2.0)  # the last frame's outputs

    def full_pass(self, outputs):
        for c in outputs:
            c.clear()
        self.play()
        for c in outputs:
            missing = self.stamps - c.stamps()
            self.assertFalse(missing, '%s: no output for %d of %d synchronized pairs' %
                             (c.topic, len(missing), len(self.stamps)))

    def test_replay_restart_and_memory(self):
        outputs = [u.Collector(NS + '/disparity', DisparityImage), u.Collector(NS + '/depth/image_rect', Image),
                   u.Collector(NS + '/points2', PointCloud2)]
        pid = node_pid(NS + '/stereo_depth_manager')
        time.sleep(2.0)  # connections
        self.full_pass(outputs)
        first_rss = rss_kib(pid)

        for c in outputs:
            c.clear()
        self.play(stop_after=5.0)  # stop mid-bag
        self.assertTrue(outputs[0].stamps() <= self.stamps)
        self.full_pass(outputs)    # restart: time jumps back to the bag's start
        self.full_pass(outputs)
        last_rss = rss_kib(pid)
        print('resident memory: %d KiB after pass 1, %d KiB after pass 4' % (first_rss, last_rss))
        self.assertLess(abs(last_rss - first_rss) / float(first_rss), 0.05,
                        'resident memory %d KiB after the passes vs %d KiB after the first' % (last_rss, first_rss))
        msg = outputs[2].get(sorted(self.stamps)[0])
        self.assertEqual((msg.width, msg.height), (336, 93))  # 1344 x 372 decimated by 4
        d = outputs[0].get(sorted(self.stamps)[0])
        self.assertEqual(d.header.frame_id, FRAME)
        self.assertAlmostEqual(d.T, BASELINE, places=4)


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'bag_replay', BagReplay)
