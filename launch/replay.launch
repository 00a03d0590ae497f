<!-- Stereo depth on a recorded bag: rosbag play publishes /clock and every node runs on the bag's time.
     By default the node runs stereo_depth.launch's live settings, as on a robot: the live model, the network at
     input_scale 0.5 and 1 iteration (SGBM at the input's scale). For the offline quality of
     `mlg_stereo infer` (seconds a frame on a CPU; play the bag slowly, e.g. rate:=0.1) give the default model
     at full scale with more iterations:
       roslaunch mlg_stereo replay.launch bag:=/path/pair.bag input_scale:=0 iterations:=32 \
         model:=$(rospack find mlg_stereo)/models/mlg_stereo_default.safetensors
     Example: roslaunch mlg_stereo replay.launch bag:=/path/pair.bag camera:=/my_stereo approximate_sync:=true rviz:=true -->
<launch>
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <arg name="loop" default="false"/>
  <arg name="camera" default="stereo"/>
  <arg name="model" default="$(find mlg_stereo)/models/mlg_stereo_live.safetensors"/>  <!-- stereo_depth.launch's -->
  <arg name="backend" default="mlg"/>
  <arg name="device" default="cpu"/>
  <arg name="approximate_sync" default="false"/>
  <arg name="input_scale" default="$(eval 0.5 if backend == 'mlg' else 0.0)"/>  <!-- stereo_depth.launch's; 0 = auto -->
  <arg name="iterations" default=""/>                 <!-- empty: stereo_depth.launch's (the live 1) -->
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
    <!-- iterations goes in only when given, so stereo_depth.launch's default stays the one definition. -->
    <arg if="$(eval iterations != '')" name="iterations" value="$(arg iterations)"/>
    <arg name="max_disparity" value="$(arg max_disparity)"/>
  </include>
  <!-- loop is a flag of rosbag play, so it goes in only when asked for ($(eval) must be the whole attribute). -->
  <node pkg="rosbag" type="play" name="player" required="true" output="screen"
        args="$(eval '--clock -r ' + str(arg('rate')) + (' --loop ' if loop else ' ') + str(arg('bag')))"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" ns="$(arg camera)"
        args="-d $(find mlg_stereo)/config/stereo_depth.rviz -f $(arg frame)"/>
</launch>
