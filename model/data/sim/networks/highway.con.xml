<?xml version="1.0" encoding="UTF-8"?>
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="main_up" to="accel" fromLane="0" toLane="1"/>
    <connection from="main_up" to="accel" fromLane="1" toLane="2"/>
    <connection from="main_up" to="accel" fromLane="2" toLane="3"/>
    <connection from="ramp"    to="accel" fromLane="0" toLane="0"/>
    <!-- accel lane 0 (the acceleration lane) has no successor: ramp traffic must merge left -->
    <connection from="accel" to="main_down" fromLane="1" toLane="0"/>
    <connection from="accel" to="main_down" fromLane="2" toLane="1"/>
    <connection from="accel" to="main_down" fromLane="3" toLane="2"/>
</connections>
