<!-- Stereo depth for a rectified camera pair, as a drop-in for stereo_image_proc's disparity/point cloud part.
     Inputs:  <camera>/<left>/<image>, <camera>/<left>/camera_info, <camera>/<right>/<image>,
              <camera>/<right>/camera_info (rectified: rectify upstream; <image> is image_rect by default)
     Outputs: <camera>/disparity, <camera>/depth/image_rect + depth/camera_info, <camera>/points2,
              <camera>/confidence, <camera>/disparity_image, /diagnostics
     A stereo_image_proc in the same namespace publishes disparity and points2 too: run one of them, or give this
     one its own namespace (camera:=/my_stereo_mlg left:=/my_stereo/left right:=/my_stereo/right).
     Example (the network with the live settings below, a pair whose left and right stamps differ):
       roslaunch mlg_stereo stereo_depth.launch camera:=/my_stereo left:=left right:=right approximate_sync:=true
     Every setting of cfg/StereoDepth.cfg is an argument here with the .cfg's default, except where a comment says
     the launch file starts with the live-camera value instead. Parameters: docs/ros.md. -->
<launch>
  <arg name="camera" default="stereo"/>                <!-- namespace of the pair -->
  <arg name="left" default="left"/>                    <!-- sub-namespace of the left camera -->
  <arg name="right" default="right"/>
  <arg name="image" default="image_rect"/>             <!-- image topic in both sub-namespaces; image_rect_color for a coloured cloud -->
  <!-- weights file: the live model, distilled from the default model for these live settings
       (docs/training.md, "The live model"). For mlg_stereo infer's quality give the default model with
       input_scale:=0 iterations:=32: model:=$(rospack find mlg_stereo)/models/mlg_stereo_default.safetensors
       (an empty value means the default model too) -->
  <arg name="model" default="$(find mlg_stereo)/models/mlg_stereo_live.safetensors"/>
  <arg name="backend" default="mlg"/>                  <!-- mlg | sgbm | torchscript -->
  <arg name="config" default=""/>                      <!-- mlg random-weights configuration (tests) -->
  <arg name="device" default="cpu"/>                   <!-- cpu | cuda | cuda:N -->
  <arg name="precision" default="auto"/>               <!-- auto (bf16 features on AVX512-BF16 CPUs) | fp32 | fp16 | bf16 -->
  <arg name="num_threads" default="0"/>                <!-- 0 = all cores -->
  <!-- SGBM's parameters, stereo_image_proc | opencv (OpenCV's recommended settings: block 5, 3-way; docs/ros.md):
       backend:=sgbm's (stereo_image_proc's, as its users know it), and the mlg backend's SGBM fusion (OpenCV's:
       better on every selection set, docs/training.md) -->
  <arg name="sgbm_preset" default="stereo_image_proc"/>
  <arg name="fusion_sgbm_preset" default="opencv"/>
  <arg name="approximate_sync" default="false"/>       <!-- false: ExactTime (identical stamps) -->
  <arg name="approximate_sync_max_interval" default="0.0"/>
  <arg name="queue_size" default="5"/>
  <arg name="image_transport" default="raw"/>
  <arg name="depth_encoding" default="32FC1"/>         <!-- 32FC1 metres (NaN) | 16UC1 millimetres (0) -->
  <!-- 32FC1: REP 117's +Inf beyond max_depth or at zero disparity, -Inf below min_depth; false: NaN for all
       three. 16UC1 has no infinities: always 0. -->
  <arg name="depth_rep117" default="true"/>
  <!-- Initial dynamic reconfigure values (rqt_reconfigure changes them at run time). -->
  <!-- Live-camera defaults (the rate and accuracy they give: README, docs/performance.md "A live camera");
       input_scale:=0 iterations:=32 with the default model gives the offline quality of `mlg_stereo infer`. -->
  <arg name="iterations" default="1"/>                 <!-- at most (1: as precise as 5 with the refinements, docs/training.md) -->
  <arg name="warm_start" default="false"/>             <!-- start from the previous frame's result (costs accuracy with the shipped weights) -->
  <arg name="convergence_px" default="0.1"/>           <!-- stop iterating below this mean update, px; 0 = never -->
  <arg name="refinement_radius" default="6"/>         <!-- mlg: full-resolution refinement band, px; 0 = off -->
  <arg name="sgbm_fusion" default="true"/>             <!-- mlg: SGBM's disparity where it answers and matches clearly better -->
  <arg name="learned_refinement" default="true"/>      <!-- mlg: the model file's learned full-resolution refinement -->
  <arg name="sgbm_averaging" default="true"/>          <!-- mlg: the mean of the result and SGBM where they agree within 4 px -->
  <arg name="guided_upsampling" default="true"/>       <!-- at input_scale < 1: enlarge guided by the left image; false = nearest -->
  <arg name="refine_at_input_size" default="false"/>   <!-- at input_scale < 1: fusion and learned refinement at the input's size (~60 ms more) -->
  <arg name="max_disparity" default="256"/>           <!-- input-image pixels, as stereo_image_proc's range -->
  <!-- 0 = auto: the range fits the model's trained one. The network at half scale (a live camera's rate); SGBM
       at the input's, as stereo_image_proc. -->
  <arg name="input_scale" default="$(eval 0.5 if backend == 'mlg' else 0.0)"/>
  <arg name="max_latency_ms" default="0.0"/>           <!-- budget from arrival to publication, ms; 0 = off -->
  <arg name="min_depth" default="0.0"/>                <!-- m: nearer is invalid (-Inf with depth_rep117) -->
  <arg name="max_depth" default="1000.0"/>             <!-- m: farther is invalid (+Inf with depth_rep117) -->
  <arg name="confidence_threshold" default="0.0"/>     <!-- pixels of lower confidence are invalid; 0 keeps all -->
  <arg name="point_cloud_decimation" default="1"/>
  <arg name="points_max_rate" default="0.0"/>
  <!-- the dummy pair matched once at start, at these settings: your camera's size, so that its first frame is
       not the one that pays for the allocator pools and caches -->
  <arg name="warmup_width" default="640"/>
  <arg name="warmup_height" default="480"/>
  <arg name="manager" default="stereo_depth_manager"/> <!-- an existing manager when start_manager is false -->
  <arg name="start_manager" default="true"/>
  <arg name="respawn" default="false"/>
  <!-- libgomp's threads spin about 3 ms at every barrier by default: beside another busy process that makes a
       frame many times slower. Sleeping at once (spin count 0) costs each barrier a wake-up, which on a
       virtual machine's idle core made the live settings 1.7x slower. A short spin (GOMP_SPINCOUNT: busy-wait
       iterations before sleeping) keeps most of both: through ROS 0.8-1.8 Hz more than with 0 in each of 5 pairs
       of runs, 1.3-1.4x the time of no spin beside a busy process (docs/performance.md, "A short spin before
       sleeping"). ACTIVE, not PASSIVE, beside it: where the process holds more OpenMP threads than cores (another
       nodelet's OpenMP in the same manager, a second team) libgomp replaces the spin count by its "throttled"
       one, 0 under PASSIVE and 1000 under ACTIVE, so under PASSIVE the short spin is lost exactly then; with
       GOMP_SPINCOUNT set, ACTIVE does not spin beyond it (docs/performance.md, "Wait policy"). 0 where the
       cores are shared with busy nodes. Read when the manager starts: a manager of your own needs the same
       variables. -->
  <arg name="omp_wait_policy" default="ACTIVE"/>
  <arg name="omp_spin_count" default="1000"/>

  <group ns="$(arg camera)">
    <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
          output="screen" respawn="$(arg respawn)">
      <env name="OMP_WAIT_POLICY" value="$(arg omp_wait_policy)"/>
      <env name="GOMP_SPINCOUNT" value="$(arg omp_spin_count)"/>
      <!-- One malloc arena: the frames run on the node's worker thread, the model is loaded on another, and
           glibc's per-thread arenas give freed heaps back to the system, to be faulted in again (a frame on a
           second thread: ~6000 page faults and 205 ms against 150 with one arena in bench; through ROS 5.9-6.1
           Hz against 5.7-5.9, within this host's spread; docs/performance.md "Wait policy") -->
      <env name="MALLOC_ARENA_MAX" value="1"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="stereo_depth" output="screen" respawn="$(arg respawn)"
          args="load mlg_stereo/stereo_depth $(arg manager)">
      <remap from="left/image_rect" to="$(arg left)/$(arg image)"/>
      <remap from="left/camera_info" to="$(arg left)/camera_info"/>
      <remap from="right/image_rect" to="$(arg right)/$(arg image)"/>
      <remap from="right/camera_info" to="$(arg right)/camera_info"/>
      <param name="model" value="$(arg model)"/>
      <param name="backend" value="$(arg backend)"/>
      <param name="config" value="$(arg config)"/>
      <param name="device" value="$(arg device)"/>
      <param name="precision" value="$(arg precision)"/>
      <param name="num_threads" value="$(arg num_threads)"/>
      <param name="sgbm_preset" value="$(arg sgbm_preset)"/>
      <param name="fusion_sgbm_preset" value="$(arg fusion_sgbm_preset)"/>
      <param name="approximate_sync" value="$(arg approximate_sync)"/>
      <param name="approximate_sync_max_interval" value="$(arg approximate_sync_max_interval)"/>
      <param name="queue_size" value="$(arg queue_size)"/>
      <param name="image_transport" value="$(arg image_transport)"/>
      <param name="depth_encoding" value="$(arg depth_encoding)"/>
      <param name="warmup_width" value="$(arg warmup_width)"/>
      <param name="warmup_height" value="$(arg warmup_height)"/>
      <param name="depth_rep117" value="$(arg depth_rep117)"/>
      <param name="iterations" value="$(arg iterations)"/>
      <param name="refinement_radius" value="$(arg refinement_radius)"/>
      <param name="sgbm_fusion" value="$(arg sgbm_fusion)"/>
      <param name="learned_refinement" value="$(arg learned_refinement)"/>
      <param name="sgbm_averaging" value="$(arg sgbm_averaging)"/>
      <param name="guided_upsampling" value="$(arg guided_upsampling)"/>
      <param name="refine_at_input_size" value="$(arg refine_at_input_size)"/>
      <param name="max_disparity" value="$(arg max_disparity)"/>
      <param name="input_scale" value="$(arg input_scale)"/>
      <param name="max_latency_ms" value="$(arg max_latency_ms)"/>
      <param name="warm_start" value="$(arg warm_start)"/>
      <param name="convergence_px" value="$(arg convergence_px)"/>
      <param name="min_depth" value="$(arg min_depth)"/>
      <param name="max_depth" value="$(arg max_depth)"/>
      <param name="confidence_threshold" value="$(arg confidence_threshold)"/>
      <param name="point_cloud_decimation" value="$(arg point_cloud_decimation)"/>
      <param name="points_max_rate" value="$(arg points_max_rate)"/>
    </node>
  </group>
</launch>
