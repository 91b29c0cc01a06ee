<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T23:58:20.615841+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway.nod.xml"/>
        <edge-files value="highway.edg.xml"/>
        <connection-files value="highway.con.xml"/>
    </input>

    <output>
        <output-file value="highway.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,-88.25,2200.00,0.00" origBoundary="0.00,-88.25,2200.00,0.00" projParameter="!"/>

    <edge id=":merge_end_0" function="internal">
        <lane id=":merge_end_0_0" index="0" speed="33.33" length="8.00" width="3.50" shape="1246.00,-8.75 1254.00,-8.75"/>
        <lane id=":merge_end_0_1" index="1" speed="33.33" length="8.00" width="3.50" shape="1246.00,-5.25 1254.00,-5.25"/>
        <lane id=":merge_end_0_2" index="2" speed="33.33" length="8.00" width="3.50" shape="1246.00,-1.75 1254.00,-1.75"/>
    </edge>
    <edge id=":merge_start_0" function="internal">
        <lane id=":merge_start_0_0" index="0" speed="27.77" length="3.00" width="3.50" shape="998.50,-12.26 1001.50,-12.25"/>
    </edge>
    <edge id=":merge_start_1" function="internal">
        <lane id=":merge_start_1_0" index="0" speed="33.33" length="3.00" width="3.50" shape="998.50,-8.75 1001.50,-8.75"/>
        <lane id=":merge_start_1_1" index="1" speed="33.33" length="3.00" width="3.50" shape="998.50,-5.25 1001.50,-5.25"/>
        <lane id=":merge_start_1_2" index="2" speed="33.33" length="3.00" width="3.50" shape="998.50,-1.75 1001.50,-1.75"/>
    </edge>

    <edge id="accel" from="merge_start" to="merge_end" priority="10">
        <lane id="accel_0" index="0" speed="33.33" length="244.50" width="3.50" acceleration="1" shape="1001.50,-12.25 1246.00,-12.25"/>
        <lane id="accel_1" index="1" speed="33.33" length="244.50" width="3.50" shape="1001.50,-8.75 1246.00,-8.75"/>
        <lane id="accel_2" index="2" speed="33.33" length="244.50" width="3.50" shape="1001.50,-5.25 1246.00,-5.25"/>
        <lane id="accel_3" index="3" speed="33.33" length="244.50" width="3.50" shape="1001.50,-1.75 1246.00,-1.75"/>
    </edge>
    <edge id="main_down" from="merge_end" to="hw_out" priority="10">
        <lane id="main_down_0" index="0" speed="33.33" length="946.00" width="3.50" shape="1254.00,-8.75 2200.00,-8.75"/>
        <lane id="main_down_1" index="1" speed="33.33" length="946.00" width="3.50" shape="1254.00,-5.25 2200.00,-5.25"/>
        <lane id="main_down_2" index="2" speed="33.33" length="946.00" width="3.50" shape="1254.00,-1.75 2200.00,-1.75"/>
    </edge>
    <edge id="main_up" from="hw_in" to="merge_start" priority="10">
        <lane id="main_up_0" index="0" speed="33.33" length="998.50" width="3.50" shape="0.00,-8.75 998.50,-8.75"/>
        <lane id="main_up_1" index="1" speed="33.33" length="998.50" width="3.50" shape="0.00,-5.25 998.50,-5.25"/>
        <lane id="main_up_2" index="2" speed="33.33" length="998.50" width="3.50" shape="0.00,-1.75 998.50,-1.75"/>
    </edge>
    <edge id="ramp" from="ramp_in" to="merge_start" priority="5" shape="600.00,-88.25 610.00,-84.41 620.00,-80.67 630.00,-77.02 640.00,-73.48 650.00,-70.03 660.00,-66.67 670.00,-63.42 680.00,-60.26 690.00,-57.20 700.00,-54.23 710.00,-51.37 720.00,-48.60 730.00,-45.92 740.00,-43.35 750.00,-40.87 760.00,-38.49 770.00,-36.21 780.00,-34.02 790.00,-31.93 800.00,-29.94 810.00,-28.04 820.00,-26.24 830.00,-24.54 840.00,-22.94 850.00,-21.43 860.00,-20.02 870.00,-18.71 880.00,-17.50 890.00,-16.38 900.00,-15.36 910.00,-14.44 920.00,-13.61 930.00,-12.88 940.00,-12.25 950.00,-11.71 960.00,-11.28 970.00,-10.94 980.00,-10.69 990.00,-10.55 1000.00,-10.50">
        <lane id="ramp_0" index="0" speed="22.22" length="407.71" width="3.50" shape="600.63,-89.88 610.62,-86.05 620.61,-82.31 630.59,-78.67 640.58,-75.13 650.56,-71.69 660.55,-68.33 670.53,-65.09 680.52,-61.93 690.51,-58.88 700.49,-55.91 710.47,-53.05 720.46,-50.29 730.44,-47.61 740.43,-45.05 750.41,-42.57 760.40,-40.19 770.38,-37.92 780.37,-35.73 790.35,-33.64 800.33,-31.66 810.32,-29.76 820.30,-27.96 830.28,-26.27 840.27,-24.67 850.25,-23.16 860.24,-21.75 870.22,-20.45 880.20,-19.24 890.19,-18.12 900.17,-17.10 910.15,-16.18 920.14,-15.35 930.12,-14.63 940.10,-14.00 950.08,-13.46 960.07,-13.03 970.05,-12.69 980.03,-12.44 990.02,-12.30 998.50,-12.26"/>
    </edge>

    <junction id="hw_in" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-10.50"/>
    <junction id="hw_out" type="dead_end" x="2200.00" y="0.00" incLanes="main_down_0 main_down_1 main_down_2" intLanes="" shape="2200.00,-10.50 2200.00,0.00"/>
    <junction id="merge_end" type="priority" x="1250.00" y="0.00" incLanes="accel_0 accel_1 accel_2 accel_3" intLanes=":merge_end_0_0 :merge_end_0_1 :merge_end_0_2" shape="1254.00,0.00 1254.00,-10.50 1250.96,-11.41 1249.04,-13.09 1247.81,-13.74 1246.00,-14.00 1246.00,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="merge_start" type="priority" x="1000.00" y="0.00" incLanes="ramp_0 main_up_0 main_up_1 main_up_2" intLanes=":merge_start_0_0 :merge_start_1_0 :merge_start_1_1 :merge_start_1_2" shape="1001.50,0.00 1001.50,-14.00 998.50,-14.01 998.50,0.00">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="ramp_in" type="dead_end" x="600.00" y="-88.25" incLanes="" intLanes="" shape="600.00,-88.25 601.25,-91.52"/>

    <connection from="accel" to="main_down" fromLane="1" toLane="0" via=":merge_end_0_0" dir="s" state="M"/>
    <connection from="accel" to="main_down" fromLane="2" toLane="1" via=":merge_end_0_1" dir="s" state="M"/>
    <connection from="accel" to="main_down" fromLane="3" toLane="2" via=":merge_end_0_2" dir="s" state="M"/>
    <connection from="main_up" to="accel" fromLane="0" toLane="1" via=":merge_start_1_0" dir="s" state="M"/>
    <connection from="main_up" to="accel" fromLane="1" toLane="2" via=":merge_start_1_1" dir="s" state="M"/>
    <connection from="main_up" to="accel" fromLane="2" toLane="3" via=":merge_start_1_2" dir="s" state="M"/>
    <connection from="ramp" to="accel" fromLane="0" toLane="0" via=":merge_start_0_0" dir="s" state="M"/>

    <connection from=":merge_end_0" to="main_down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":merge_end_0" to="main_down" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":merge_end_0" to="main_down" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":merge_start_0" to="accel" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":merge_start_1" to="accel" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":merge_start_1" to="accel" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":merge_start_1" to="accel" fromLane="2" toLane="3" dir="s" state="M"/>

</net>
