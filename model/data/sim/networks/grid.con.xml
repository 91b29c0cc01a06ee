<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T23:27:06.557390+00:00 by Eclipse SUMO netconvert 1.28.0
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

<connections version="1.20" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="A0A1" to="A1B1" fromLane="0" toLane="0"/>
    <connection from="A0A1" to="A1A2" fromLane="0" toLane="0"/>
    <connection from="A0A1" to="A1A2" fromLane="1" toLane="1"/>
    <connection from="A0A1" to="A1left1" fromLane="1" toLane="1"/>

    <connection from="A0B0" to="B0bottom1" fromLane="0" toLane="0"/>
    <connection from="A0B0" to="B0C0" fromLane="0" toLane="0"/>
    <connection from="A0B0" to="B0C0" fromLane="1" toLane="1"/>
    <connection from="A0B0" to="B0B1" fromLane="1" toLane="1"/>

    <connection from="A0bottom0"/>

    <connection from="A0left0"/>

    <connection from="A1A0" to="A0left0" fromLane="0" toLane="0"/>
    <connection from="A1A0" to="A0bottom0" fromLane="0" toLane="0"/>
    <connection from="A1A0" to="A0bottom0" fromLane="1" toLane="1"/>
    <connection from="A1A0" to="A0B0" fromLane="1" toLane="1"/>

    <connection from="A1A2" to="A2B2" fromLane="0" toLane="0"/>
    <connection from="A1A2" to="A2top0" fromLane="0" toLane="0"/>
    <connection from="A1A2" to="A2top0" fromLane="1" toLane="1"/>
    <connection from="A1A2" to="A2left2" fromLane="1" toLane="1"/>

    <connection from="A1B1" to="B1B0" fromLane="0" toLane="0"/>
    <connection from="A1B1" to="B1C1" fromLane="0" toLane="0"/>
    <connection from="A1B1" to="B1C1" fromLane="1" toLane="1"/>
    <connection from="A1B1" to="B1B2" fromLane="1" toLane="1"/>

    <connection from="A1left1"/>

    <connection from="A2A1" to="A1left1" fromLane="0" toLane="0"/>
    <connection from="A2A1" to="A1A0" fromLane="0" toLane="0"/>
    <connection from="A2A1" to="A1A0" fromLane="1" toLane="1"/>
    <connection from="A2A1" to="A1B1" fromLane="1" toLane="1"/>

    <connection from="A2B2" to="B2B1" fromLane="0" toLane="0"/>
    <connection from="A2B2" to="B2C2" fromLane="0" toLane="0"/>
    <connection from="A2B2" to="B2C2" fromLane="1" toLane="1"/>
    <connection from="A2B2" to="B2top1" fromLane="1" toLane="1"/>

    <connection from="A2left2"/>

    <connection from="A2top0"/>

    <connection from="B0A0" to="A0A1" fromLane="0" toLane="0"/>
    <connection from="B0A0" to="A0left0" fromLane="0" toLane="0"/>
    <connection from="B0A0" to="A0left0" fromLane="1" toLane="1"/>
    <connection from="B0A0" to="A0bottom0" fromLane="1" toLane="1"/>

    <connection from="B0B1" to="B1C1" fromLane="0" toLane="0"/>
    <connection from="B0B1" to="B1B2" fromLane="0" toLane="0"/>
    <connection from="B0B1" to="B1B2" fromLane="1" toLane="1"/>
    <connection from="B0B1" to="B1A1" fromLane="1" toLane="1"/>

    <connection from="B0C0" to="C0bottom2" fromLane="0" toLane="0"/>
    <connection from="B0C0" to="C0right0" fromLane="0" toLane="0"/>
    <connection from="B0C0" to="C0right0" fromLane="1" toLane="1"/>
    <connection from="B0C0" to="C0C1" fromLane="1" toLane="1"/>

    <connection from="B0bottom1"/>

    <connection from="B1A1" to="A1A2" fromLane="0" toLane="0"/>
    <connection from="B1A1" to="A1left1" fromLane="0" toLane="0"/>
    <connection from="B1A1" to="A1left1" fromLane="1" toLane="1"/>
    <connection from="B1A1" to="A1A0" fromLane="1" toLane="1"/>

    <connection from="B1B0" to="B0A0" fromLane="0" toLane="0"/>
    <connection from="B1B0" to="B0bottom1" fromLane="0" toLane="0"/>
    <connection from="B1B0" to="B0bottom1" fromLane="1" toLane="1"/>
    <connection from="B1B0" to="B0C0" fromLane="1" toLane="1"/>

    <connection from="B1B2" to="B2C2" fromLane="0" toLane="0"/>
    <connection from="B1B2" to="B2top1" fromLane="0" toLane="0"/>
    <connection from="B1B2" to="B2top1" fromLane="1" toLane="1"/>
    <connection from="B1B2" to="B2A2" fromLane="1" toLane="1"/>

    <connection from="B1C1" to="C1C0" fromLane="0" toLane="0"/>
    <connection from="B1C1" to="C1right1" fromLane="0" toLane="0"/>
    <connection from="B1C1" to="C1right1" fromLane="1" toLane="1"/>
    <connection from="B1C1" to="C1C2" fromLane="1" toLane="1"/>

    <connection from="B2A2" to="A2top0" fromLane="0" toLane="0"/>
    <connection from="B2A2" to="A2left2" fromLane="0" toLane="0"/>
    <connection from="B2A2" to="A2left2" fromLane="1" toLane="1"/>
    <connection from="B2A2" to="A2A1" fromLane="1" toLane="1"/>

    <connection from="B2B1" to="B1A1" fromLane="0" toLane="0"/>
    <connection from="B2B1" to="B1B0" fromLane="0" toLane="0"/>
    <connection from="B2B1" to="B1B0" fromLane="1" toLane="1"/>
    <connection from="B2B1" to="B1C1" fromLane="1" toLane="1"/>

    <connection from="B2C2" to="C2C1" fromLane="0" toLane="0"/>
    <connection from="B2C2" to="C2right2" fromLane="0" toLane="0"/>
    <connection from="B2C2" to="C2right2" fromLane="1" toLane="1"/>
    <connection from="B2C2" to="C2top2" fromLane="1" toLane="1"/>

    <connection from="B2top1"/>

    <connection from="C0B0" to="B0B1" fromLane="0" toLane="0"/>
    <connection from="C0B0" to="B0A0" fromLane="0" toLane="0"/>
    <connection from="C0B0" to="B0A0" fromLane="1" toLane="1"/>
    <connection from="C0B0" to="B0bottom1" fromLane="1" toLane="1"/>

    <connection from="C0C1" to="C1right1" fromLane="0" toLane="0"/>
    <connection from="C0C1" to="C1C2" fromLane="0" toLane="0"/>
    <connection from="C0C1" to="C1C2" fromLane="1" toLane="1"/>
    <connection from="C0C1" to="C1B1" fromLane="1" toLane="1"/>

    <connection from="C0bottom2"/>

    <connection from="C0right0"/>

    <connection from="C1B1" to="B1B2" fromLane="0" toLane="0"/>
    <connection from="C1B1" to="B1A1" fromLane="0" toLane="0"/>
    <connection from="C1B1" to="B1A1" fromLane="1" toLane="1"/>
    <connection from="C1B1" to="B1B0" fromLane="1" toLane="1"/>

    <connection from="C1C0" to="C0B0" fromLane="0" toLane="0"/>
    <connection from="C1C0" to="C0bottom2" fromLane="0" toLane="0"/>
    <connection from="C1C0" to="C0bottom2" fromLane="1" toLane="1"/>
    <connection from="C1C0" to="C0right0" fromLane="1" toLane="1"/>

    <connection from="C1C2" to="C2right2" fromLane="0" toLane="0"/>
    <connection from="C1C2" to="C2top2" fromLane="0" toLane="0"/>
    <connection from="C1C2" to="C2top2" fromLane="1" toLane="1"/>
    <connection from="C1C2" to="C2B2" fromLane="1" toLane="1"/>

    <connection from="C1right1"/>

    <connection from="C2B2" to="B2top1" fromLane="0" toLane="0"/>
    <connection from="C2B2" to="B2A2" fromLane="0" toLane="0"/>
    <connection from="C2B2" to="B2A2" fromLane="1" toLane="1"/>
    <connection from="C2B2" to="B2B1" fromLane="1" toLane="1"/>

    <connection from="C2C1" to="C1B1" fromLane="0" toLane="0"/>
    <connection from="C2C1" to="C1C0" fromLane="0" toLane="0"/>
    <connection from="C2C1" to="C1C0" fromLane="1" toLane="1"/>
    <connection from="C2C1" to="C1right1" fromLane="1" toLane="1"/>

    <connection from="C2right2"/>

    <connection from="C2top2"/>

    <connection from="bottom0A0" to="A0B0" fromLane="0" toLane="0"/>
    <connection from="bottom0A0" to="A0A1" fromLane="0" toLane="0"/>
    <connection from="bottom0A0" to="A0A1" fromLane="1" toLane="1"/>
    <connection from="bottom0A0" to="A0left0" fromLane="1" toLane="1"/>

    <connection from="bottom1B0" to="B0C0" fromLane="0" toLane="0"/>
    <connection from="bottom1B0" to="B0B1" fromLane="0" toLane="0"/>
    <connection from="bottom1B0" to="B0B1" fromLane="1" toLane="1"/>
    <connection from="bottom1B0" to="B0A0" fromLane="1" toLane="1"/>

    <connection from="bottom2C0" to="C0right0" fromLane="0" toLane="0"/>
    <connection from="bottom2C0" to="C0C1" fromLane="0" toLane="0"/>
    <connection from="bottom2C0" to="C0C1" fromLane="1" toLane="1"/>
    <connection from="bottom2C0" to="C0B0" fromLane="1" toLane="1"/>

    <connection from="left0A0" to="A0bottom0" fromLane="0" toLane="0"/>
    <connection from="left0A0" to="A0B0" fromLane="0" toLane="0"/>
    <connection from="left0A0" to="A0B0" fromLane="1" toLane="1"/>
    <connection from="left0A0" to="A0A1" fromLane="1" toLane="1"/>

    <connection from="left1A1" to="A1A0" fromLane="0" toLane="0"/>
    <connection from="left1A1" to="A1B1" fromLane="0" toLane="0"/>
    <connection from="left1A1" to="A1B1" fromLane="1" toLane="1"/>
    <connection from="left1A1" to="A1A2" fromLane="1" toLane="1"/>

    <connection from="left2A2" to="A2A1" fromLane="0" toLane="0"/>
    <connection from="left2A2" to="A2B2" fromLane="0" toLane="0"/>
    <connection from="left2A2" to="A2B2" fromLane="1" toLane="1"/>
    <connection from="left2A2" to="A2top0" fromLane="1" toLane="1"/>

    <connection from="right0C0" to="C0C1" fromLane="0" toLane="0"/>
    <connection from="right0C0" to="C0B0" fromLane="0" toLane="0"/>
    <connection from="right0C0" to="C0B0" fromLane="1" toLane="1"/>
    <connection from="right0C0" to="C0bottom2" fromLane="1" toLane="1"/>

    <connection from="right1C1" to="C1C2" fromLane="0" toLane="0"/>
    <connection from="right1C1" to="C1B1" fromLane="0" toLane="0"/>
    <connection from="right1C1" to="C1B1" fromLane="1" toLane="1"/>
    <connection from="right1C1" to="C1C0" fromLane="1" toLane="1"/>

    <connection from="right2C2" to="C2top2" fromLane="0" toLane="0"/>
    <connection from="right2C2" to="C2B2" fromLane="0" toLane="0"/>
    <connection from="right2C2" to="C2B2" fromLane="1" toLane="1"/>
    <connection from="right2C2" to="C2C1" fromLane="1" toLane="1"/>

    <connection from="top0A2" to="A2left2" fromLane="0" toLane="0"/>
    <connection from="top0A2" to="A2A1" fromLane="0" toLane="0"/>
    <connection from="top0A2" to="A2A1" fromLane="1" toLane="1"/>
    <connection from="top0A2" to="A2B2" fromLane="1" toLane="1"/>

    <connection from="top1B2" to="B2A2" fromLane="0" toLane="0"/>
    <connection from="top1B2" to="B2B1" fromLane="0" toLane="0"/>
    <connection from="top1B2" to="B2B1" fromLane="1" toLane="1"/>
    <connection from="top1B2" to="B2C2" fromLane="1" toLane="1"/>

    <connection from="top2C2" to="C2B2" fromLane="0" toLane="0"/>
    <connection from="top2C2" to="C2C1" fromLane="0" toLane="0"/>
    <connection from="top2C2" to="C2C1" fromLane="1" toLane="1"/>
    <connection from="top2C2" to="C2right2" fromLane="1" toLane="1"/>

</connections>
