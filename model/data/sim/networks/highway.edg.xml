<?xml version="1.0" encoding="UTF-8"?>
<!-- The ramp is the parabola y = -10.5 - 77.75 ((1000 - x) / 400)^2 sampled every 10 m (a polyline with
     few vertices turns vehicles by degrees in one step). Lane 0 is the rightmost. "accel" has the acceleration lane as lane 0; it ends at merge_end. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="main_up"   from="hw_in"       to="merge_start" numLanes="3" speed="33.33" width="3.5" priority="10"/>
    <edge id="accel"     from="merge_start" to="merge_end"   numLanes="4" speed="33.33" width="3.5" priority="10"/>
    <edge id="main_down" from="merge_end"   to="hw_out"      numLanes="3" speed="33.33" width="3.5" priority="10"/>
    <edge id="ramp"      from="ramp_in"     to="merge_start" numLanes="1" speed="22.22" width="3.5" priority="5"
          shape="600.0,-88.25 610.0,-84.41 620.0,-80.67 630.0,-77.02 640.0,-73.48 650.0,-70.03 660.0,-66.67 670.0,-63.42 680.0,-60.26 690.0,-57.20 700.0,-54.23 710.0,-51.37 720.0,-48.60 730.0,-45.92 740.0,-43.35 750.0,-40.87 760.0,-38.49 770.0,-36.21 780.0,-34.02 790.0,-31.93 800.0,-29.94 810.0,-28.04 820.0,-26.24 830.0,-24.54 840.0,-22.94 850.0,-21.43 860.0,-20.02 870.0,-18.71 880.0,-17.50 890.0,-16.38 900.0,-15.36 910.0,-14.44 920.0,-13.61 930.0,-12.88 940.0,-12.25 950.0,-11.71 960.0,-11.28 970.0,-10.94 980.0,-10.69 990.0,-10.55 1000.0,-10.50"/>
</edges>
