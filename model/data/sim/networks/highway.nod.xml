<?xml version="1.0" encoding="UTF-8"?>
<!-- 3-lane highway (2.2 km, along +x) with an on-ramp and a 250 m acceleration lane. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="hw_in"       x="0.0"    y="0.0"   type="priority"/>
    <node id="merge_start" x="1000.0" y="0.0"   type="priority"/>
    <node id="merge_end"   x="1250.0" y="0.0"   type="priority"/>
    <node id="hw_out"      x="2200.0" y="0.0"   type="priority"/>
    <node id="ramp_in"     x="600.0"  y="-88.25" type="priority"/>
</nodes>
