<!-- The whole stack on the shipped office map: map server, simulator (the robot), Voronoi global planner and the
     SoLo local planner, all on the simulator's clock (lock-step). Run it with
       solonav ros launch                        (add rviz:=true to open RViz with rviz/solonav.rviz)
     Goals: the three of `solonav navigate`, visited in the order of least travel; send more on /goals
     (geometry_msgs/PoseArray) or one on /move_base_simple/goal (RViz's "2D Nav Goal"). -->
<launch>
  <arg name="map" default="$(find solonav)/../../data/maps/office.yaml"/>
  <arg name="humans" default="6"/>
  <arg name="goals" default="17.5,5 3.75,11.35 10.5,1"/>
  <arg name="rviz" default="false"/>
  <arg name="speed" default="1.0"/>  <!-- simulated seconds per wall second -->
  <param name="/use_sim_time" value="true"/>

  <node pkg="solonav" type="solonav_ros" name="solonav_map_server" args="map-server $(arg map) --frame map"/>
  <node pkg="solonav" type="solonav_ros" name="solonav_sim" output="screen" required="true"
        args="sim --map $(arg map) --start 2,7 --humans $(arg humans) --visible --frame map --speed $(arg speed)"/>
  <node pkg="solonav" type="solonav_ros" name="solonav_planner" args="planner" output="screen">
    <param name="global_frame" value="map"/>
    <param name="rate" value="4.0"/>            <!-- the simulator's 0.25 s step -->
    <param name="wait_for_people" value="true"/> <!-- lock-step: plan on the people of the same step -->
  </node>
  <node pkg="solonav" type="solonav_ros" name="solonav_global_planner" output="screen"
        args="global-planner --frame map --goals $(arg goals)"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find solonav)/rviz/solonav.rviz"/>
</launch>
