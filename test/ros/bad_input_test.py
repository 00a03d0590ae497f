#!/usr/bin/python3
"""Bad input never crashes the node: each case is reported (topic + reason) and the next good frame works."""
import time
import unittest

import numpy as np
import rospy
import rostest
from rosgraph_msgs.msg import Log
from stereo_msgs.msg import DisparityImage

import stereo_test_utils as u

W, H = 96, 64
FX, CX, CY, B = 100.0, 48.0, 32.0, 0.1
NS = '/stereo'
T = {k: NS + '/' + k for k in ('left/image_rect', 'left/camera_info', 'right/image_rect', 'right/camera_info')}


class BadInput(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('bad_input_test')
        cls.rosout = u.RosoutWatch()
        cls.inputs = u.StereoInput(NS)
        cls.disparity = u.Collector(NS + '/disparity', DisparityImage)
        cls.left, cls.right = u.plane_pair(H, W, 10)
        assert cls.inputs.wait_connected(30)

    def good_pair(self, stamp):
        return u.Pair(self.left, self.right, FX, CX, CX, CY, B, stamp)

    def assert_alive(self, case):
        pair, out = u.publish_until(self.inputs, self.good_pair, self.disparity, timeout=20)
        self.assertIsNotNone(out, 'no output for a good frame after: ' + case)

    def spoil_and_check(self, case, spoil, topic, *words):
        self.assert_alive('start of ' + case)
        pair = self.good_pair(rospy.Time.now())
        spoil(pair)
        pair.publish(self.inputs)
        line = self.rosout.wait_for(topic, *words, timeout=10)
        self.assertIsNotNone(line, '%s: no error naming %s and %s' % (case, topic, words))
        self.assertIsNone(self.disparity.wait(pair.left.header.stamp, 1.0), case + ': a bad frame was published')
        self.assert_alive(case)

    def test_unsupported_encoding(self):
        def spoil(p):
            p.left = u.image_msg(np.zeros((H, W), np.float32), '32FC1', p.left.header.stamp)
        self.spoil_and_check('encoding', spoil, T['left/image_rect'], "unsupported encoding '32FC1'")

    def test_left_right_sizes_differ(self):
        def spoil(p):
            stamp = p.left.header.stamp
            p.right = u.image_msg(self.right[:, :80].copy(), 'mono8', stamp)
            p.right_info = u.info_msg(80, H, FX, CX, CY, -FX * B, stamp)
        self.spoil_and_check('sizes', spoil, T['right/image_rect'], 'image is 80x64', 'left image is 96x64')

    def test_truncated_image_data(self):
        def spoil(p):
            p.right.data = p.right.data[:100]
        self.spoil_and_check('truncated', spoil, T['right/image_rect'], 'data holds 100 bytes')

    def test_camera_info_size_differs_from_image(self):
        def spoil(p):
            p.left_info.width = 640
        self.spoil_and_check('info size', spoil, T['left/camera_info'], 'camera_info is 640x64')

    def test_fx_differs(self):
        def spoil(p):
            p.right_info.P = list(p.right_info.P)
            p.right_info.P[0] = 120.0
        self.spoil_and_check('fx', spoil, T['right/camera_info'], 'fx of the rectified pair differ')

    def test_cy_differs(self):
        def spoil(p):
            p.right_info.P = list(p.right_info.P)
            p.right_info.P[6] = 40.0
        self.spoil_and_check('cy', spoil, T['right/camera_info'], 'cy of the rectified pair differ')

    def test_separate_right_optical_frame_gives_depth(self):
        # ZED / RealSense style: each camera in its own optical frame. Not bad input: the pair gives depth in
        # the left frame, and the node says once, at WARN, that the right frame id is ignored.
        def driver_pair(stamp):
            p = self.good_pair(stamp)
            p.right.header.frame_id = p.right_info.header.frame_id = 'cam_right_optical'
            return p
        pair, out = u.publish_until(self.inputs, driver_pair, self.disparity, timeout=20)
        self.assertIsNotNone(out, 'a pair with its own right optical frame must give depth')
        self.assertEqual(out.header.frame_id, pair.left.header.frame_id)
        line = self.rosout.wait_for(T['right/camera_info'], "'cam_right_optical'", 'ignored', min_level=Log.WARN,
                                    timeout=10)
        self.assertIsNotNone(line, 'the ignored right frame id must be reported at WARN')

    def test_baseline_not_positive(self):
        def spoil(p):
            p.right_info.P = list(p.right_info.P)
            p.right_info.P[3] = FX * B
        self.spoil_and_check('baseline', spoil, T['right/camera_info'], 'baseline', 'must be > 0')

    def test_uncalibrated_camera_info(self):
        def spoil(p):
            p.left_info.P = [0.0] * 12
        self.spoil_and_check('uncalibrated', spoil, T['left/camera_info'], 'is the camera calibrated?')

    def test_missing_camera_info(self):
        self.assert_alive('start of missing camera_info')
        end = time.time() + 4.0
        while time.time() < end:
            p = self.good_pair(rospy.Time.now())
            self.inputs.publish(p.left, p.left_info, p.right, None)
            time.sleep(0.2)
        line = self.rosout.wait_for('no message on ' + T['right/camera_info'], timeout=5)
        self.assertIsNotNone(line, 'no error naming the silent camera_info topic')
        self.assert_alive('missing camera_info')

    def test_stamps_never_sync(self):
        self.assert_alive('start of unsynchronized stamps')
        end = time.time() + 4.0
        while time.time() < end:
            stamp = rospy.Time.now()
            p = self.good_pair(stamp)
            late = stamp + rospy.Duration(0, 1000000)
            p.right.header.stamp = late
            p.right_info.header.stamp = late
            p.publish(self.inputs)
            time.sleep(0.2)
        line = self.rosout.wait_for('stamps never match', T['left/image_rect'], T['right/image_rect'], timeout=5)
        self.assertIsNotNone(line, 'no error explaining that the stamps never match')
        self.assert_alive('unsynchronized stamps')


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'bad_input', BadInput)
