#!/usr/bin/python3
"""Model and parameter failures surface at start, naming the file, never on the first frame."""
import os
import subprocess
import tempfile
import unittest

import roslib.packages
import rospy
import rostest

import stereo_test_utils as u


def run_node(name, **params):
    exe = roslib.packages.find_node('mlg_stereo', 'stereo_depth_node')[0]
    args = [exe, '__name:=' + name] + ['_%s:=%s' % kv for kv in params.items()]
    proc = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60)
    return proc.returncode, proc.stdout.decode('utf-8', 'replace')


class StartupFailure(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('startup_failure_test')

    def test_missing_model_exits_nonzero_naming_file(self):
        path = '/nonexistent/dir/model.safetensors'
        rc, out = run_node('missing_model', backend='mlg', model=path)
        self.assertNotEqual(rc, 0, out)
        self.assertIn(path, out)

    def test_broken_model_exits_nonzero_naming_file(self):
        for backend, suffix in (('mlg', '.safetensors'), ('torchscript', '.pt')):
            with tempfile.NamedTemporaryFile(suffix=suffix, delete=False) as f:
                f.write(b'this is not a model')
            try:
                rc, out = run_node('broken_' + backend, backend=backend, model=f.name)
                self.assertNotEqual(rc, 0, out)
                self.assertIn(f.name, out, backend)
            finally:
                os.unlink(f.name)

    def test_bad_parameter_exits_nonzero(self):
        rc, out = run_node('bad_backend', backend='nonsense')
        self.assertNotEqual(rc, 0, out)
        self.assertIn("'nonsense'", out)

    def test_nodelet_reports_missing_model_in_diagnostics(self):
        diag = u.DiagnosticsWatch('broken')
        v = diag.wait_for(lambda v, m: 'not running' in m, 20)
        self.assertIsNotNone(v, 'the failed nodelet must say so in /diagnostics')
        self.assertIn('/nonexistent/mlg_missing.safetensors', diag.message)
        self.assertEqual(diag.level, 2, 'a model that fails to load is an ERROR in diagnostics')


if __name__ == '__main__':
    rostest.rosrun('mlg_stereo', 'startup_failure', StartupFailure)
