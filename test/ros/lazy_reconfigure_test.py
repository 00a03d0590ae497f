#!/usr/bin/python3
"""No subscriber -> no input subscription and no inference; dynamic reconfigure applies on the next frame."""
import time
import unittest

import dynamic_reconfigure.client
import rospy
import rostest
from sensor_msgs.msg import Image, PointCloud2
from stereo_msgs.msg import DisparityImage

import stereo_test_utils as u

W, H = 128, 64
FX, CX, CY, B = 100.0, 64.0, 32.0, 0.1
NS = '/stereo'


class LazyAndReconfigure(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('lazy_reconfigure_test')
        cls.inputs = u.StereoInput(NS)
        cls.diag = u.DiagnosticsWatch(NS + '/stereo_depth')
        cls.left, cls.right = u.plane_pair(H, W, 12)

    def pair(self, stamp):
        return u.Pair(self.left, self.right, FX, CX, CX, CY, B, stamp)

    def publish_for(self, seconds):
        end = time.time() + seconds
        while time.time() < end:
            self.pair(rospy.Time.now()).publish(self.inputs)
            time.sleep(0.1)

    def inference_count(self):
        v = self.diag.wait_for(lambda v, m: 'inference count' in v, 10)
        return int(v['inference count'])

    def test_0_out_of_range_launch_value_reported(self):
        v = self.diag.wait_for(lambda v, m: 'reconfigure adjustments' in v, 15)
        self.assertIsNotNone(v)
        self.assertIn('stereo_depth/iterations = 500 is outside [1, 64]; using 64', v['reconfigure adjustments'])
        client = dynamic_reconfigure.client.Client(NS + '/stereo_depth', timeout=20)
        self.assertEqual(client.get_configuration(timeout=10)['iterations'], 64, 'the clamped value must be in effect')

    def test_1_lazy_subscription(self):
        v = self.diag.wait_for(lambda v, m: v.get('inputs subscribed') == 'false', 15)
        self.assertIsNotNone(v, 'inputs must be unsubscribed while nothing listens')
        self.publish_for(2.0)
        self.assertEqual(self.inputs.connections(), 0, 'the node subscribed to its inputs without a subscriber')
        self.assertEqual(self.inference_count(), 0, 'inference ran without a subscriber')

        depth = u.Collector(NS + '/depth/image_rect', Image)
        self.assertTrue(self.inputs.wait_connected(15), 'a depth subscriber must subscribe the inputs')
        _, out = u.publish_until(self.inputs, self.pair, depth, timeout=20)
        self.assertIsNotNone(out)
        v = self.diag.wait_for(lambda v, m: int(v.get('published depth', '0')) > 0, 10)
        self.assertIsNotNone(v)
        self.assertEqual(v['published points2'], '0', 'points2 computed without a subscriber')
        self.assertEqual(v['published disparity'], '0', 'disparity computed without a subscriber')

        depth.close()
        self.assertTrue(u.wait_until(lambda: self.inputs.connections() == 0, 15), 'inputs kept after the last unsubscribe')
        before = self.inference_count()
        self.publish_for(1.5)
        time.sleep(0.5)
        self.assertEqual(self.inference_count(), before, 'inference ran after the last subscriber left')

    def test_2_reconfigure_applies_on_next_frame(self):
        disparity = u.Collector(NS + '/disparity', DisparityImage)
        self.assertTrue(self.inputs.wait_connected(15))
        client = dynamic_reconfigure.client.Client(NS + '/stereo_depth', timeout=20)
        cfg = client.update_configuration({'iterations': 8, 'max_disparity': 96})
        self.assertEqual((cfg['iterations'], cfg['max_disparity']), (8, 96))
        pair, out = u.publish_until(self.inputs, self.pair, disparity, timeout=20)
        self.assertIsNotNone(out)
        self.assertAlmostEqual(out.max_disparity, 96.0, places=3, msg='the next frame must use the new range')
        v = self.diag.wait_for(lambda v, m: v.get('iterations') == '8' and v.get('max_disparity') == '96', 10)
        self.assertIsNotNone(v, 'diagnostics must report the settings in effect: %s' % self.diag.values())

        cfg = client.update_configuration({'max_disparity': 100})  # input pixels: stands as given
        self.assertEqual(cfg['max_disparity'], 100)
        pair, out = u.publish_until(self.inputs, self.pair, disparity, timeout=20)
        self.assertIsNotNone(out)
        self.assertAlmostEqual(out.max_disparity, 112.0, places=3, msg='SGBM searches the next multiple of 16')

        cfg = client.update_configuration({'max_disparity': 5000, 'iterations': 1000})  # beyond the cfg range
        self.assertEqual((cfg['max_disparity'], cfg['iterations']), (3072, 64))
        v = self.diag.wait_for(lambda v, m: 'iterations = 1000' in v.get('reconfigure adjustments', ''), 10)
        self.assertIsNotNone(v, 'a run-time value beyond the .cfg range must be reported: %s' % self.diag.values())
        notes = v['reconfigure adjustments']
        self.assertIn('stereo_depth/iterations = 1000 is outside [1, 64]; using 64', notes)
        self.assertIn('stereo_depth/max_disparity = 5000 is outside [16, 3072]; using 3072', notes)
        client.update_configuration({'max_disparity': 64})
        pair, out = u.publish_until(self.inputs, self.pair, disparity, timeout=20)
        self.assertAlmostEqual(out.max_disparity, 64.0, places=3)
        v = self.diag.wait_for(lambda v, m: v.get('iterations') == '64' and v.get('max_disparity') == '64', 10)
        self.assertIsNotNone(v, 'clamped values must be the ones in effect: %s' % self.diag.values())
        disparity.close()


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'lazy_reconfigure', LazyAndReconfigure)
