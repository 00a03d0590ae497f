<library path="lib/libmlg_stereo_nodelet">
  <class name="mlg_stereo/stereo_depth" type="mlg_stereo::ros1::StereoDepthNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Rectified stereo pair in; disparity (stereo_msgs/DisparityImage), metric depth (REP 118), an organised
      point cloud and a confidence image out, from a learned (mlg, torchscript) or classical (sgbm) matcher.
    </description>
  </class>
</library>
