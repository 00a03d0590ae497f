<!-- A real pair published at a steady rate, and its depth. Default sample: the Middlebury 2006 "Aloe" pair
     shipped by Debian's opencv-doc (1282 x 1110, full size). Its calibration is APPROXIMATE: Middlebury 2006
     gives f = 3740 px and a baseline of 160 mm for the full-size images and an offset dmin = 270 px between the
     image disparity and the true one, which is a principal-point difference: cx_right = cx_left + 270.
     Example: roslaunch mlg_stereo demo.launch                (the shipped model, a few seconds a frame on 2 CPU cores)
              roslaunch mlg_stereo demo.launch rviz:=true
              roslaunch mlg_stereo demo.launch backend:=sgbm   (stereo_image_proc's classical matcher)
              roslaunch mlg_stereo demo.launch snapshot:=/tmp/aloe   (stores the first frame's outputs, then ends) -->
<launch>
  <arg name="left" default="/usr/share/doc/opencv-doc/examples/data/aloeL.jpg"/>
  <arg name="right" default="/usr/share/doc/opencv-doc/examples/data/aloeR.jpg"/>
  <arg name="fx" default="3740.0"/>
  <arg name="cx_left" default="641.0"/>
  <arg name="cx_right" default="911.0"/>
  <arg name="cy" default="555.0"/>
  <arg name="baseline" default="0.160"/>
  <arg name="rate" default="2.0"/>
  <arg name="camera" default="stereo"/>
  <arg name="frame" default="stereo_left_optical_frame"/>
  <arg name="backend" default="mlg"/>
  <arg name="model" default=""/>
  <arg name="device" default="cpu"/>
  <arg name="input_scale" default="0.0"/>              <!-- 0 = auto: the range fits the model's trained one -->
  <arg name="max_disparity" default="256"/>            <!-- input pixels: Aloe's ground truth reaches 211 px -->
  <arg name="rviz" default="false"/>
  <arg name="snapshot" default=""/>                    <!-- a folder: store one frame there and end the launch -->

  <node pkg="mlg_stereo" type="stereo_pair_publisher" name="stereo_pair_publisher" ns="$(arg camera)"
        output="screen" required="true">
    <param name="left" value="$(arg left)"/>
    <param name="right" value="$(arg right)"/>
    <param name="fx" value="$(arg fx)"/>
    <param name="cx_left" value="$(arg cx_left)"/>
    <param name="cx_right" value="$(arg cx_right)"/>
    <param name="cy" value="$(arg cy)"/>
    <param name="baseline" value="$(arg baseline)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="frame_id" value="$(arg frame)"/>
  </node>
  <include file="$(find mlg_stereo)/launch/stereo_depth.launch">
    <arg name="camera" value="$(arg camera)"/>
    <arg name="backend" value="$(arg backend)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="device" value="$(arg device)"/>
    <arg name="input_scale" value="$(arg input_scale)"/>
    <arg name="max_disparity" value="$(arg max_disparity)"/>
  </include>
  <node if="$(eval snapshot != '')" pkg="mlg_stereo" type="depth_snapshot" name="depth_snapshot"
        ns="$(arg camera)" output="screen" required="true">
    <param name="out_dir" value="$(arg snapshot)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" ns="$(arg camera)"
        args="-d $(find mlg_stereo)/config/stereo_depth.rviz -f $(arg frame)"/>
</launch>
