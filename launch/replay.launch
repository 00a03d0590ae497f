<!-- Stereo depth on a recorded bag: rosbag play publishes /clock and every node runs on the bag's time.
     Example: roslaunch mlg_stereo replay.launch bag:=/path/pair.bag backend:=sgbm rviz:=true -->
<launch>
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <arg name="loop" default="false"/>
  <arg name="camera" default="stereo"/>
  <arg name="model" default=""/>
  <arg name="backend" default="mlg"/>
  <arg name="device" default="cpu"/>
  <arg name="approximate_sync" default="false"/>
  <arg name="input_scale" default="0.0"/>             <!-- 0 = auto -->
  <arg name="max_disparity" default="256"/>           <!-- input-image pixels -->
  <arg name="rviz" default="false"/>
  <arg name="frame" default="stereo_left_optical_frame"/>  <!-- rviz's fixed frame: the bag's left optical frame -->

  <param name="/use_sim_time" value="true"/>
  <include file="$(find mlg_stereo)/launch/stereo_depth.launch">
    <arg name="camera" value="$(arg camera)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="backend" value="$(arg backend)"/>
    <arg name="device" value="$(arg device)"/>
    <arg name="approximate_sync" value="$(arg approximate_sync)"/>
    <arg name="input_scale" value="$(arg input_scale)"/>
    <arg name="max_disparity" value="$(arg max_disparity)"/>
  </include>
  <!-- loop is a flag of rosbag play, so it goes in only when asked for. -->
  <node pkg="rosbag" type="play" name="player" required="true" output="screen"
        args="--clock -r $(arg rate) $(eval '--loop' if loop else '') $(arg bag)"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" ns="$(arg camera)"
        args="-d $(find mlg_stereo)/config/stereo_depth.rviz -f $(arg frame)"/>
</launch>
