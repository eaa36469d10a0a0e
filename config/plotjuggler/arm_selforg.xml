<?xml version='1.0' encoding='UTF-8'?>
<!-- arm_selforg in PlotJuggler: plotjuggler -l share/arm_selforg/config/plotjuggler/arm_selforg.xml
     (live: the "ROS2 Topic Subscriber" streamer; a bag: File > Load data, then this layout).
     controller/internals/data[i] is field i of the internals row (arm_selforg/graph/internals.py):
     2 = U (J), 3 = f (1/s), 5 = E_t (J), 8 = f_limit (1/s). metrics/target is the followed object,
     -1 while exploring (the phase). -->
<root>
 <tabbed_widget parent="main_window" name="Main Window">
  <Tab containers="1" tab_name="arm_selforg">
   <Container>
    <DockSplitter orientation="-" sizes="0.2;0.2;0.15;0.15;0.15;0.15" count="6">
     <DockArea name="U and E_t (J)">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <limitY/>
       <curve name="/controller/internals/data[2]" color="#1f77b4"/>
       <curve name="/controller/internals/data[5]" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="f and f_limit (1/s)">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <limitY/>
       <curve name="/controller/internals/data[3]" color="#2ca02c"/>
       <curve name="/controller/internals/data[8]" color="#7f7f7f"/>
      </plot>
     </DockArea>
     <DockArea name="phase: followed object (-1 exploring)">
      <plot flip_x="false" flip_y="false" style="Steps" mode="TimeSeries">
       <limitY/>
       <curve name="/metrics/target/data" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="arm: joint angles (rad)">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <limitY/>
       <curve name="/joint_states/shoulder_joint/position" color="#17becf"/>
       <curve name="/joint_states/elbow_joint/position" color="#bcbd22"/>
      </plot>
     </DockArea>
     <DockArea name="hand (m, base frame)">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <limitY/>
       <curve name="/hand/point/x" color="#1f77b4"/>
       <curve name="/hand/point/y" color="#ff7f0e"/>
       <curve name="/hand/point/z" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="P_close and P_new">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <limitY min="0" max="1"/>
       <curve name="/metrics/p_close/data" color="#9467bd"/>
       <curve name="/metrics/p_new/data" color="#8c564b"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="ROS2 Topic Subscriber">
   <use_header_stamp value="false"/>
   <discard_large_arrays value="true"/>
   <max_array_size value="100"/>
   <boolean_strings_to_number value="true"/>
   <remove_suffix_from_strings value="true"/>
   <selected_topics value="/controller/internals;/metrics/target;/joint_states;/hand;/metrics/p_close;/metrics/p_new"/>
  </plugin>
 </Plugins>
 <previouslyLoaded_Streamer name="ROS2 Topic Subscriber"/>
</root>
