#!/usr/bin/python3
"""mlg backend plumbing with random weights: every output at input size, input stamp, left frame."""
import unittest

import dynamic_reconfigure.client
import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from stereo_msgs.msg import DisparityImage

import stereo_test_utils as u

W, H = 128, 64
NS = '/stereo'


class MlgPlumbing(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('mlg_plumbing_test')
        cls.diag = u.DiagnosticsWatch(NS + '/stereo_depth')
        cls.output_status = u.DiagnosticsWatch(NS + '/stereo_depth', task='output')
        # Either it loaded (the warm-up takes a while on the CPU) or it reports why not.
        cls.values = cls.diag.wait_for(lambda v, m: 'warm-up latency (ms)' in v or 'not running' in m, 180)

    def setUp(self):
        if self.values is None:
            self.fail('no diagnostics from the nodelet')
        if 'not built yet' in self.diag.message:
            self.skipTest('mlg backend not built yet: ' + self.diag.message)
        if 'not running' in self.diag.message:
            self.fail(self.diag.message)

    def test_diagnostics_report_the_operator_check(self):
        # The start-up check of libtorch's operators (operator_check.hpp): "N of 5 operators right ...".
        v = self.diag.wait_for(lambda v, m: 'libtorch operators' in v, 30)
        self.assertIsNotNone(v, self.diag.values())
        self.assertRegex(v['libtorch operators'], r'^\d of 5 operators right \(checked against float64\)', v)

    def test_outputs_shapes_stamps_frames(self):
        inputs = u.StereoInput(NS)
        outs = {
            'disparity': u.Collector(NS + '/disparity', DisparityImage),
            'depth': u.Collector(NS + '/depth/image_rect', Image),
            'depth_info': u.Collector(NS + '/depth/camera_info', CameraInfo),
            'points': u.Collector(NS + '/points2', PointCloud2),
            'confidence': u.Collector(NS + '/confidence', Image),
        }
        self.assertTrue(inputs.wait_connected(20))
        left, right = u.plane_pair(H, W, 8)
        make = lambda stamp: u.Pair(np.dstack([left] * 3), np.dstack([right] * 3), 100.0, 64.0, 64.0, 32.0, 0.1,
                                    stamp, 'rgb8')
        pair, disp = u.publish_until(inputs, make, outs['disparity'], timeout=120, period=5.0)
        self.assertIsNotNone(disp, 'no output from the mlg backend')
        stamp = pair.left.header.stamp
        for name, col in outs.items():
            msg = col.wait(stamp, 30)
            self.assertIsNotNone(msg, name)
            self.assertEqual(msg.header.stamp, stamp, name)
            self.assertEqual(msg.header.frame_id, u.FRAME, name)
        self.assertEqual((disp.image.width, disp.image.height), (W, H))
        self.assertEqual((outs['depth'].get(stamp).width, outs['depth'].get(stamp).height), (W, H))
        self.assertEqual((outs['points'].get(stamp).width, outs['points'].get(stamp).height), (W, H))
        # diagnostic_updater's frequency and timestamp status of the published frames counts them.
        out = self.output_status.wait_for(lambda v, m: int(v.get('Events since startup', '0')) > 0, 10)
        self.assertIsNotNone(out, self.output_status.values())
        self.assertIn('Duration of window (s)', out)
        conf = u.float_array(outs['confidence'].get(stamp))
        self.assertTrue(np.all((conf >= 0) & (conf <= 1)))
        # The network's own confidence (not the 0/1 validity SGBM gets): random weights spread it.
        self.assertTrue(np.any((conf > 0.01) & (conf < 0.99)), 'mlg confidence looks like a validity mask')

        client = dynamic_reconfigure.client.Client(NS + '/stereo_depth', timeout=20)
        client.update_configuration({'iterations': 3})
        pair, disp = u.publish_until(inputs, make, outs['disparity'], timeout=120, period=5.0)
        self.assertIsNotNone(disp)
        v = self.diag.wait_for(lambda v, m: v.get('iterations') == '3', 10)
        self.assertIsNotNone(v)
        self.assertEqual(v['iterations used by backend'], '3')
        # Pairs 5 s apart are no stream: with warm_start on each still starts cold, and diagnostics say why.
        self.assertEqual(v['warm_start'], 'on', v)
        self.assertTrue(v['last frame started'].startswith('cold: '), v)

        # A latency budget no frame can meet: the refinement stops after its one guaranteed iteration, and
        # the miss is counted; without the budget all configured iterations run again.
        client.update_configuration({'iterations': 12, 'max_latency_ms': 1.0})
        pair, disp = u.publish_until(inputs, make, outs['disparity'], timeout=120, period=5.0)
        self.assertIsNotNone(disp)
        v = self.diag.wait_for(lambda v, m: v.get('iterations') == '12' and v.get('max_latency_ms') == '1', 10)
        self.assertIsNotNone(v, self.diag.values())
        self.assertEqual(v['iterations used by backend'], '1', v)
        self.assertGreater(int(v['latency budget misses']), 0, v)
        client.update_configuration({'max_latency_ms': 0.0})
        pair, disp = u.publish_until(inputs, make, outs['disparity'], timeout=120, period=5.0)
        v = self.diag.wait_for(lambda v, m: v.get('max_latency_ms') == 'off', 10)
        self.assertIsNotNone(v, self.diag.values())
        self.assertEqual(v['iterations used by backend'], '12', v)


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'mlg_plumbing', MlgPlumbing)
