<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T23:27:06.556976+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <sumo-net-file value="/tmp/tmpucdaheqe/grid_raw.net.xml"/>
    </input>

    <output>
        <plain-output-prefix value="grid"/>
    </output>

    <processing>
        <geometry.min-radius.fix.railways value="false"/>
        <geometry.avoid-overlap value="false"/>
        <geometry.max-grade.fix value="false"/>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<nodes version="1.20" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,540.00,540.00" origBoundary="0.00,0.00,540.00,540.00" projParameter="!"/>

    <node id="A0" x="120.00" y="120.00" type="traffic_light" tl="A0"/>
    <node id="A1" x="120.00" y="270.00" type="traffic_light" tl="A1"/>
    <node id="A2" x="120.00" y="420.00" type="traffic_light" tl="A2"/>
    <node id="B0" x="270.00" y="120.00" type="traffic_light" tl="B0"/>
    <node id="B1" x="270.00" y="270.00" type="traffic_light" tl="B1"/>
    <node id="B2" x="270.00" y="420.00" type="traffic_light" tl="B2"/>
    <node id="C0" x="420.00" y="120.00" type="traffic_light" tl="C0"/>
    <node id="C1" x="420.00" y="270.00" type="traffic_light" tl="C1"/>
    <node id="C2" x="420.00" y="420.00" type="traffic_light" tl="C2"/>
    <node id="bottom0" x="120.00" y="0.00" type="dead_end" fringe="outer"/>
    <node id="bottom1" x="270.00" y="0.00" type="dead_end" fringe="outer"/>
    <node id="bottom2" x="420.00" y="0.00" type="dead_end" fringe="outer"/>
    <node id="left0" x="0.00" y="120.00" type="dead_end" fringe="outer"/>
    <node id="left1" x="0.00" y="270.00" type="dead_end" fringe="outer"/>
    <node id="left2" x="0.00" y="420.00" type="dead_end" fringe="outer"/>
    <node id="right0" x="540.00" y="120.00" type="dead_end" fringe="outer"/>
    <node id="right1" x="540.00" y="270.00" type="dead_end" fringe="outer"/>
    <node id="right2" x="540.00" y="420.00" type="dead_end" fringe="outer"/>
    <node id="top0" x="120.00" y="540.00" type="dead_end" fringe="outer"/>
    <node id="top1" x="270.00" y="540.00" type="dead_end" fringe="outer"/>
    <node id="top2" x="420.00" y="540.00" type="dead_end" fringe="outer"/>
</nodes>
