<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T23:58:21.144865+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="grid.nod.xml"/>
        <edge-files value="grid.edg.xml"/>
        <connection-files value="grid.con.xml"/>
        <tllogic-files value="grid.tll.xml"/>
    </input>

    <output>
        <output-file value="grid.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <building_defaults>
        <default.junctions.radius value="8"/>
    </building_defaults>

    <junctions>
        <no-turnarounds value="true"/>
        <junctions.corner-detail value="8"/>
        <junctions.internal-link-detail value="12"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="8" junctionLinkDetail="12" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,540.00,540.00" origBoundary="0.00,0.00,540.00,540.00" projParameter="!"/>

    <edge id=":A0_0" function="internal">
        <lane id=":A0_0_0" index="0" speed="8.36" length="15.57" shape="115.20,134.40 115.12,132.73 114.88,131.23 114.49,129.88 113.93,128.69 113.22,127.66 112.34,126.78 111.31,126.07 110.12,125.51 108.77,125.12 107.27,124.88 105.60,124.80"/>
    </edge>
    <edge id=":A0_1" function="internal">
        <lane id=":A0_1_0" index="0" speed="13.89" length="28.80" shape="115.20,134.40 115.20,105.60"/>
        <lane id=":A0_1_1" index="1" speed="13.89" length="28.80" shape="118.40,134.40 118.40,105.60"/>
    </edge>
    <edge id=":A0_3" function="internal">
        <lane id=":A0_3_0" index="0" speed="10.65" length="5.84" shape="118.40,134.40 118.53,131.62 118.93,129.11 119.08,128.61"/>
    </edge>
    <edge id=":A0_16" function="internal">
        <lane id=":A0_16_0" index="0" speed="10.65" length="20.11" shape="119.08,128.61 119.59,126.86 120.52,124.88 121.71,123.16 123.16,121.71 124.88,120.52 126.86,119.59 129.11,118.93 131.62,118.53 134.40,118.40"/>
    </edge>
    <edge id=":A0_4" function="internal">
        <lane id=":A0_4_0" index="0" speed="8.36" length="15.57" shape="134.40,124.80 132.73,124.88 131.23,125.12 129.88,125.51 128.69,126.07 127.66,126.78 126.78,127.66 126.07,128.69 125.51,129.88 125.12,131.23 124.88,132.73 124.80,134.40"/>
    </edge>
    <edge id=":A0_5" function="internal">
        <lane id=":A0_5_0" index="0" speed="13.89" length="28.80" shape="134.40,124.80 105.60,124.80"/>
        <lane id=":A0_5_1" index="1" speed="13.89" length="28.80" shape="134.40,121.60 105.60,121.60"/>
    </edge>
    <edge id=":A0_7" function="internal">
        <lane id=":A0_7_0" index="0" speed="10.65" length="5.84" shape="134.40,121.60 131.62,121.47 129.11,121.07 128.61,120.92"/>
    </edge>
    <edge id=":A0_17" function="internal">
        <lane id=":A0_17_0" index="0" speed="10.65" length="20.11" shape="128.61,120.92 126.86,120.41 124.88,119.48 123.16,118.29 121.71,116.84 120.52,115.12 119.59,113.14 118.93,110.89 118.53,108.38 118.40,105.60"/>
    </edge>
    <edge id=":A0_8" function="internal">
        <lane id=":A0_8_0" index="0" speed="8.36" length="15.57" shape="124.80,105.60 124.88,107.27 125.12,108.77 125.51,110.12 126.07,111.31 126.78,112.34 127.66,113.22 128.69,113.93 129.88,114.49 131.23,114.88 132.73,115.12 134.40,115.20"/>
    </edge>
    <edge id=":A0_9" function="internal">
        <lane id=":A0_9_0" index="0" speed="13.89" length="28.80" shape="124.80,105.60 124.80,134.40"/>
        <lane id=":A0_9_1" index="1" speed="13.89" length="28.80" shape="121.60,105.60 121.60,134.40"/>
    </edge>
    <edge id=":A0_11" function="internal">
        <lane id=":A0_11_0" index="0" speed="10.65" length="5.84" shape="121.60,105.60 121.47,108.38 121.07,110.89 120.92,111.39"/>
    </edge>
    <edge id=":A0_18" function="internal">
        <lane id=":A0_18_0" index="0" speed="10.65" length="20.11" shape="120.92,111.39 120.41,113.14 119.48,115.12 118.29,116.84 116.84,118.29 115.12,119.48 113.14,120.41 110.89,121.07 108.38,121.47 105.60,121.60"/>
    </edge>
    <edge id=":A0_12" function="internal">
        <lane id=":A0_12_0" index="0" speed="8.36" length="15.57" shape="105.60,115.20 107.27,115.12 108.77,114.88 110.12,114.49 111.31,113.93 112.34,113.22 113.22,112.34 113.93,111.31 114.49,110.12 114.88,108.77 115.12,107.27 115.20,105.60"/>
    </edge>
    <edge id=":A0_13" function="internal">
        <lane id=":A0_13_0" index="0" speed="13.89" length="28.80" shape="105.60,115.20 134.40,115.20"/>
        <lane id=":A0_13_1" index="1" speed="13.89" length="28.80" shape="105.60,118.40 134.40,118.40"/>
    </edge>
    <edge id=":A0_15" function="internal">
        <lane id=":A0_15_0" index="0" speed="10.65" length="5.84" shape="105.60,118.40 108.38,118.53 110.89,118.93 111.39,119.08"/>
    </edge>
    <edge id=":A0_19" function="internal">
        <lane id=":A0_19_0" index="0" speed="10.65" length="20.11" shape="111.39,119.08 113.14,119.59 115.12,120.52 116.84,121.71 118.29,123.16 119.48,124.88 120.41,126.86 121.07,129.11 121.47,131.62 121.60,134.40"/>
    </edge>
    <edge id=":A1_0" function="internal">
        <lane id=":A1_0_0" index="0" speed="8.36" length="15.57" shape="115.20,284.40 115.12,282.73 114.88,281.23 114.49,279.88 113.93,278.69 113.22,277.66 112.34,276.78 111.31,276.07 110.12,275.51 108.77,275.12 107.27,274.88 105.60,274.80"/>
    </edge>
    <edge id=":A1_1" function="internal">
        <lane id=":A1_1_0" index="0" speed="13.89" length="28.80" shape="115.20,284.40 115.20,255.60"/>
        <lane id=":A1_1_1" index="1" speed="13.89" length="28.80" shape="118.40,284.40 118.40,255.60"/>
    </edge>
    <edge id=":A1_3" function="internal">
        <lane id=":A1_3_0" index="0" speed="10.65" length="5.84" shape="118.40,284.40 118.53,281.62 118.93,279.11 119.08,278.61"/>
    </edge>
    <edge id=":A1_16" function="internal">
        <lane id=":A1_16_0" index="0" speed="10.65" length="20.11" shape="119.08,278.61 119.59,276.86 120.52,274.88 121.71,273.16 123.16,271.71 124.88,270.52 126.86,269.59 129.11,268.93 131.62,268.53 134.40,268.40"/>
    </edge>
    <edge id=":A1_4" function="internal">
        <lane id=":A1_4_0" index="0" speed="8.36" length="15.57" shape="134.40,274.80 132.73,274.88 131.23,275.12 129.88,275.51 128.69,276.07 127.66,276.78 126.78,277.66 126.07,278.69 125.51,279.88 125.12,281.23 124.88,282.73 124.80,284.40"/>
    </edge>
    <edge id=":A1_5" function="internal">
        <lane id=":A1_5_0" index="0" speed="13.89" length="28.80" shape="134.40,274.80 105.60,274.80"/>
        <lane id=":A1_5_1" index="1" speed="13.89" length="28.80" shape="134.40,271.60 105.60,271.60"/>
    </edge>
    <edge id=":A1_7" function="internal">
        <lane id=":A1_7_0" index="0" speed="10.65" length="5.84" shape="134.40,271.60 131.62,271.47 129.11,271.07 128.61,270.92"/>
    </edge>
    <edge id=":A1_17" function="internal">
        <lane id=":A1_17_0" index="0" speed="10.65" length="20.11" shape="128.61,270.92 126.86,270.41 124.88,269.48 123.16,268.29 121.71,266.84 120.52,265.12 119.59,263.14 118.93,260.89 118.53,258.38 118.40,255.60"/>
    </edge>
    <edge id=":A1_8" function="internal">
        <lane id=":A1_8_0" index="0" speed="8.36" length="15.57" shape="124.80,255.60 124.88,257.27 125.12,258.77 125.51,260.12 126.07,261.31 126.78,262.34 127.66,263.22 128.69,263.93 129.88,264.49 131.23,264.88 132.73,265.12 134.40,265.20"/>
    </edge>
    <edge id=":A1_9" function="internal">
        <lane id=":A1_9_0" index="0" speed="13.89" length="28.80" shape="124.80,255.60 124.80,284.40"/>
        <lane id=":A1_9_1" index="1" speed="13.89" length="28.80" shape="121.60,255.60 121.60,284.40"/>
    </edge>
    <edge id=":A1_11" function="internal">
        <lane id=":A1_11_0" index="0" speed="10.65" length="5.84" shape="121.60,255.60 121.47,258.38 121.07,260.89 120.92,261.39"/>
    </edge>
    <edge id=":A1_18" function="internal">
        <lane id=":A1_18_0" index="0" speed="10.65" length="20.11" shape="120.92,261.39 120.41,263.14 119.48,265.12 118.29,266.84 116.84,268.29 115.12,269.48 113.14,270.41 110.89,271.07 108.38,271.47 105.60,271.60"/>
    </edge>
    <edge id=":A1_12" function="internal">
        <lane id=":A1_12_0" index="0" speed="8.36" length="15.57" shape="105.60,265.20 107.27,265.12 108.77,264.88 110.12,264.49 111.31,263.93 112.34,263.22 113.22,262.34 113.93,261.31 114.49,260.12 114.88,258.77 115.12,257.27 115.20,255.60"/>
    </edge>
    <edge id=":A1_13" function="internal">
        <lane id=":A1_13_0" index="0" speed="13.89" length="28.80" shape="105.60,265.20 134.40,265.20"/>
        <lane id=":A1_13_1" index="1" speed="13.89" length="28.80" shape="105.60,268.40 134.40,268.40"/>
    </edge>
    <edge id=":A1_15" function="internal">
        <lane id=":A1_15_0" index="0" speed="10.65" length="5.84" shape="105.60,268.40 108.38,268.53 110.89,268.93 111.39,269.08"/>
    </edge>
    <edge id=":A1_19" function="internal">
        <lane id=":A1_19_0" index="0" speed="10.65" length="20.11" shape="111.39,269.08 113.14,269.59 115.12,270.52 116.84,271.71 118.29,273.16 119.48,274.88 120.41,276.86 121.07,279.11 121.47,281.62 121.60,284.40"/>
    </edge>
    <edge id=":A2_0" function="internal">
        <lane id=":A2_0_0" index="0" speed="8.36" length="15.57" shape="115.20,434.40 115.12,432.73 114.88,431.23 114.49,429.88 113.93,428.69 113.22,427.66 112.34,426.78 111.31,426.07 110.12,425.51 108.77,425.12 107.27,424.88 105.60,424.80"/>
    </edge>
    <edge id=":A2_1" function="internal">
        <lane id=":A2_1_0" index="0" speed="13.89" length="28.80" shape="115.20,434.40 115.20,405.60"/>
        <lane id=":A2_1_1" index="1" speed="13.89" length="28.80" shape="118.40,434.40 118.40,405.60"/>
    </edge>
    <edge id=":A2_3" function="internal">
        <lane id=":A2_3_0" index="0" speed="10.65" length="5.84" shape="118.40,434.40 118.53,431.62 118.93,429.11 119.08,428.61"/>
    </edge>
    <edge id=":A2_16" function="internal">
        <lane id=":A2_16_0" index="0" speed="10.65" length="20.11" shape="119.08,428.61 119.59,426.86 120.52,424.88 121.71,423.16 123.16,421.71 124.88,420.52 126.86,419.59 129.11,418.93 131.62,418.53 134.40,418.40"/>
    </edge>
    <edge id=":A2_4" function="internal">
        <lane id=":A2_4_0" index="0" speed="8.36" length="15.57" shape="134.40,424.80 132.73,424.88 131.23,425.12 129.88,425.51 128.69,426.07 127.66,426.78 126.78,427.66 126.07,428.69 125.51,429.88 125.12,431.23 124.88,432.73 124.80,434.40"/>
    </edge>
    <edge id=":A2_5" function="internal">
        <lane id=":A2_5_0" index="0" speed="13.89" length="28.80" shape="134.40,424.80 105.60,424.80"/>
        <lane id=":A2_5_1" index="1" speed="13.89" length="28.80" shape="134.40,421.60 105.60,421.60"/>
    </edge>
    <edge id=":A2_7" function="internal">
        <lane id=":A2_7_0" index="0" speed="10.65" length="5.84" shape="134.40,421.60 131.62,421.47 129.11,421.07 128.61,420.92"/>
    </edge>
    <edge id=":A2_17" function="internal">
        <lane id=":A2_17_0" index="0" speed="10.65" length="20.11" shape="128.61,420.92 126.86,420.41 124.88,419.48 123.16,418.29 121.71,416.84 120.52,415.12 119.59,413.14 118.93,410.89 118.53,408.38 118.40,405.60"/>
    </edge>
    <edge id=":A2_8" function="internal">
        <lane id=":A2_8_0" index="0" speed="8.36" length="15.57" shape="124.80,405.60 124.88,407.27 125.12,408.77 125.51,410.12 126.07,411.31 126.78,412.34 127.66,413.22 128.69,413.93 129.88,414.49 131.23,414.88 132.73,415.12 134.40,415.20"/>
    </edge>
    <edge id=":A2_9" function="internal">
        <lane id=":A2_9_0" index="0" speed="13.89" length="28.80" shape="124.80,405.60 124.80,434.40"/>
        <lane id=":A2_9_1" index="1" speed="13.89" length="28.80" shape="121.60,405.60 121.60,434.40"/>
    </edge>
    <edge id=":A2_11" function="internal">
        <lane id=":A2_11_0" index="0" speed="10.65" length="5.84" shape="121.60,405.60 121.47,408.38 121.07,410.89 120.92,411.39"/>
    </edge>
    <edge id=":A2_18" function="internal">
        <lane id=":A2_18_0" index="0" speed="10.65" length="20.11" shape="120.92,411.39 120.41,413.14 119.48,415.12 118.29,416.84 116.84,418.29 115.12,419.48 113.14,420.41 110.89,421.07 108.38,421.47 105.60,421.60"/>
    </edge>
    <edge id=":A2_12" function="internal">
        <lane id=":A2_12_0" index="0" speed="8.36" length="15.57" shape="105.60,415.20 107.27,415.12 108.77,414.88 110.12,414.49 111.31,413.93 112.34,413.22 113.22,412.34 113.93,411.31 114.49,410.12 114.88,408.77 115.12,407.27 115.20,405.60"/>
    </edge>
    <edge id=":A2_13" function="internal">
        <lane id=":A2_13_0" index="0" speed="13.89" length="28.80" shape="105.60,415.20 134.40,415.20"/>
        <lane id=":A2_13_1" index="1" speed="13.89" length="28.80" shape="105.60,418.40 134.40,418.40"/>
    </edge>
    <edge id=":A2_15" function="internal">
        <lane id=":A2_15_0" index="0" speed="10.65" length="5.84" shape="105.60,418.40 108.38,418.53 110.89,418.93 111.39,419.08"/>
    </edge>
    <edge id=":A2_19" function="internal">
        <lane id=":A2_19_0" index="0" speed="10.65" length="20.11" shape="111.39,419.08 113.14,419.59 115.12,420.52 116.84,421.71 118.29,423.16 119.48,424.88 120.41,426.86 121.07,429.11 121.47,431.62 121.60,434.40"/>
    </edge>
    <edge id=":B0_0" function="internal">
        <lane id=":B0_0_0" index="0" speed="8.36" length="15.57" shape="265.20,134.40 265.12,132.73 264.88,131.23 264.49,129.88 263.93,128.69 263.22,127.66 262.34,126.78 261.31,126.07 260.12,125.51 258.77,125.12 257.27,124.88 255.60,124.80"/>
    </edge>
    <edge id=":B0_1" function="internal">
        <lane id=":B0_1_0" index="0" speed="13.89" length="28.80" shape="265.20,134.40 265.20,105.60"/>
        <lane id=":B0_1_1" index="1" speed="13.89" length="28.80" shape="268.40,134.40 268.40,105.60"/>
    </edge>
    <edge id=":B0_3" function="internal">
        <lane id=":B0_3_0" index="0" speed="10.65" length="5.84" shape="268.40,134.40 268.53,131.62 268.93,129.11 269.08,128.61"/>
    </edge>
    <edge id=":B0_16" function="internal">
        <lane id=":B0_16_0" index="0" speed="10.65" length="20.11" shape="269.08,128.61 269.59,126.86 270.52,124.88 271.71,123.16 273.16,121.71 274.88,120.52 276.86,119.59 279.11,118.93 281.62,118.53 284.40,118.40"/>
    </edge>
    <edge id=":B0_4" function="internal">
        <lane id=":B0_4_0" index="0" speed="8.36" length="15.57" shape="284.40,124.80 282.73,124.88 281.23,125.12 279.88,125.51 278.69,126.07 277.66,126.78 276.78,127.66 276.07,128.69 275.51,129.88 275.12,131.23 274.88,132.73 274.80,134.40"/>
    </edge>
    <edge id=":B0_5" function="internal">
        <lane id=":B0_5_0" index="0" speed="13.89" length="28.80" shape="284.40,124.80 255.60,124.80"/>
        <lane id=":B0_5_1" index="1" speed="13.89" length="28.80" shape="284.40,121.60 255.60,121.60"/>
    </edge>
    <edge id=":B0_7" function="internal">
        <lane id=":B0_7_0" index="0" speed="10.65" length="5.84" shape="284.40,121.60 281.62,121.47 279.11,121.07 278.61,120.92"/>
    </edge>
    <edge id=":B0_17" function="internal">
        <lane id=":B0_17_0" index="0" speed="10.65" length="20.11" shape="278.61,120.92 276.86,120.41 274.88,119.48 273.16,118.29 271.71,116.84 270.52,115.12 269.59,113.14 268.93,110.89 268.53,108.38 268.40,105.60"/>
    </edge>
    <edge id=":B0_8" function="internal">
        <lane id=":B0_8_0" index="0" speed="8.36" length="15.57" shape="274.80,105.60 274.88,107.27 275.12,108.77 275.51,110.12 276.07,111.31 276.78,112.34 277.66,113.22 278.69,113.93 279.88,114.49 281.23,114.88 282.73,115.12 284.40,115.20"/>
    </edge>
    <edge id=":B0_9" function="internal">
        <lane id=":B0_9_0" index="0" speed="13.89" length="28.80" shape="274.80,105.60 274.80,134.40"/>
        <lane id=":B0_9_1" index="1" speed="13.89" length="28.80" shape="271.60,105.60 271.60,134.40"/>
    </edge>
    <edge id=":B0_11" function="internal">
        <lane id=":B0_11_0" index="0" speed="10.65" length="5.84" shape="271.60,105.60 271.47,108.38 271.07,110.89 270.92,111.39"/>
    </edge>
    <edge id=":B0_18" function="internal">
        <lane id=":B0_18_0" index="0" speed="10.65" length="20.11" shape="270.92,111.39 270.41,113.14 269.48,115.12 268.29,116.84 266.84,118.29 265.12,119.48 263.14,120.41 260.89,121.07 258.38,121.47 255.60,121.60"/>
    </edge>
    <edge id=":B0_12" function="internal">
        <lane id=":B0_12_0" index="0" speed="8.36" length="15.57" shape="255.60,115.20 257.27,115.12 258.77,114.88 260.12,114.49 261.31,113.93 262.34,113.22 263.22,112.34 263.93,111.31 264.49,110.12 264.88,108.77 265.12,107.27 265.20,105.60"/>
    </edge>
    <edge id=":B0_13" function="internal">
        <lane id=":B0_13_0" index="0" speed="13.89" length="28.80" shape="255.60,115.20 284.40,115.20"/>
        <lane id=":B0_13_1" index="1" speed="13.89" length="28.80" shape="255.60,118.40 284.40,118.40"/>
    </edge>
    <edge id=":B0_15" function="internal">
        <lane id=":B0_15_0" index="0" speed="10.65" length="5.84" shape="255.60,118.40 258.38,118.53 260.89,118.93 261.39,119.08"/>
    </edge>
    <edge id=":B0_19" function="internal">
        <lane id=":B0_19_0" index="0" speed="10.65" length="20.11" shape="261.39,119.08 263.14,119.59 265.12,120.52 266.84,121.71 268.29,123.16 269.48,124.88 270.41,126.86 271.07,129.11 271.47,131.62 271.60,134.40"/>
    </edge>
    <edge id=":B1_0" function="internal">
        <lane id=":B1_0_0" index="0" speed="8.36" length="15.57" shape="265.20,284.40 265.12,282.73 264.88,281.23 264.49,279.88 263.93,278.69 263.22,277.66 262.34,276.78 261.31,276.07 260.12,275.51 258.77,275.12 257.27,274.88 255.60,274.80"/>
    </edge>
    <edge id=":B1_1" function="internal">
        <lane id=":B1_1_0" index="0" speed="13.89" length="28.80" shape="265.20,284.40 265.20,255.60"/>
        <lane id=":B1_1_1" index="1" speed="13.89" length="28.80" shape="268.40,284.40 268.40,255.60"/>
    </edge>
    <edge id=":B1_3" function="internal">
        <lane id=":B1_3_0" index="0" speed="10.65" length="5.84" shape="268.40,284.40 268.53,281.62 268.93,279.11 269.08,278.61"/>
    </edge>
    <edge id=":B1_16" function="internal">
        <lane id=":B1_16_0" index="0" speed="10.65" length="20.11" shape="269.08,278.61 269.59,276.86 270.52,274.88 271.71,273.16 273.16,271.71 274.88,270.52 276.86,269.59 279.11,268.93 281.62,268.53 284.40,268.40"/>
    </edge>
    <edge id=":B1_4" function="internal">
        <lane id=":B1_4_0" index="0" speed="8.36" length="15.57" shape="284.40,274.80 282.73,274.88 281.23,275.12 279.88,275.51 278.69,276.07 277.66,276.78 276.78,277.66 276.07,278.69 275.51,279.88 275.12,281.23 274.88,282.73 274.80,284.40"/>
    </edge>
    <edge id=":B1_5" function="internal">
        <lane id=":B1_5_0" index="0" speed="13.89" length="28.80" shape="284.40,274.80 255.60,274.80"/>
        <lane id=":B1_5_1" index="1" speed="13.89" length="28.80" shape="284.40,271.60 255.60,271.60"/>
    </edge>
    <edge id=":B1_7" function="internal">
        <lane id=":B1_7_0" index="0" speed="10.65" length="5.84" shape="284.40,271.60 281.62,271.47 279.11,271.07 278.61,270.92"/>
    </edge>
    <edge id=":B1_17" function="internal">
        <lane id=":B1_17_0" index="0" speed="10.65" length="20.11" shape="278.61,270.92 276.86,270.41 274.88,269.48 273.16,268.29 271.71,266.84 270.52,265.12 269.59,263.14 268.93,260.89 268.53,258.38 268.40,255.60"/>
    </edge>
    <edge id=":B1_8" function="internal">
        <lane id=":B1_8_0" index="0" speed="8.36" length="15.57" shape="274.80,255.60 274.88,257.27 275.12,258.77 275.51,260.12 276.07,261.31 276.78,262.34 277.66,263.22 278.69,263.93 279.88,264.49 281.23,264.88 282.73,265.12 284.40,265.20"/>
    </edge>
    <edge id=":B1_9" function="internal">
        <lane id=":B1_9_0" index="0" speed="13.89" length="28.80" shape="274.80,255.60 274.80,284.40"/>
        <lane id=":B1_9_1" index="1" speed="13.89" length="28.80" shape="271.60,255.60 271.60,284.40"/>
    </edge>
    <edge id=":B1_11" function="internal">
        <lane id=":B1_11_0" index="0" speed="10.65" length="5.84" shape="271.60,255.60 271.47,258.38 271.07,260.89 270.92,261.39"/>
    </edge>
    <edge id=":B1_18" function="internal">
        <lane id=":B1_18_0" index="0" speed="10.65" length="20.11" shape="270.92,261.39 270.41,263.14 269.48,265.12 268.29,266.84 266.84,268.29 265.12,269.48 263.14,270.41 260.89,271.07 258.38,271.47 255.60,271.60"/>
    </edge>
    <edge id=":B1_12" function="internal">
        <lane id=":B1_12_0" index="0" speed="8.36" length="15.57" shape="255.60,265.20 257.27,265.12 258.77,264.88 260.12,264.49 261.31,263.93 262.34,263.22 263.22,262.34 263.93,261.31 264.49,260.12 264.88,258.77 265.12,257.27 265.20,255.60"/>
    </edge>
    <edge id=":B1_13" function="internal">
        <lane id=":B1_13_0" index="0" speed="13.89" length="28.80" shape="255.60,265.20 284.40,265.20"/>
        <lane id=":B1_13_1" index="1" speed="13.89" length="28.80" shape="255.60,268.40 284.40,268.40"/>
    </edge>
    <edge id=":B1_15" function="internal">
        <lane id=":B1_15_0" index="0" speed="10.65" length="5.84" shape="255.60,268.40 258.38,268.53 260.89,268.93 261.39,269.08"/>
    </edge>
    <edge id=":B1_19" function="internal">
        <lane id=":B1_19_0" index="0" speed="10.65" length="20.11" shape="261.39,269.08 263.14,269.59 265.12,270.52 266.84,271.71 268.29,273.16 269.48,274.88 270.41,276.86 271.07,279.11 271.47,281.62 271.60,284.40"/>
    </edge>
    <edge id=":B2_0" function="internal">
        <lane id=":B2_0_0" index="0" speed="8.36" length="15.57" shape="265.20,434.40 265.12,432.73 264.88,431.23 264.49,429.88 263.93,428.69 263.22,427.66 262.34,426.78 261.31,426.07 260.12,425.51 258.77,425.12 257.27,424.88 255.60,424.80"/>
    </edge>
    <edge id=":B2_1" function="internal">
        <lane id=":B2_1_0" index="0" speed="13.89" length="28.80" shape="265.20,434.40 265.20,405.60"/>
        <lane id=":B2_1_1" index="1" speed="13.89" length="28.80" shape="268.40,434.40 268.40,405.60"/>
    </edge>
    <edge id=":B2_3" function="internal">
        <lane id=":B2_3_0" index="0" speed="10.65" length="5.84" shape="268.40,434.40 268.53,431.62 268.93,429.11 269.08,428.61"/>
    </edge>
    <edge id=":B2_16" function="internal">
        <lane id=":B2_16_0" index="0" speed="10.65" length="20.11" shape="269.08,428.61 269.59,426.86 270.52,424.88 271.71,423.16 273.16,421.71 274.88,420.52 276.86,419.59 279.11,418.93 281.62,418.53 284.40,418.40"/>
    </edge>
    <edge id=":B2_4" function="internal">
        <lane id=":B2_4_0" index="0" speed="8.36" length="15.57" shape="284.40,424.80 282.73,424.88 281.23,425.12 279.88,425.51 278.69,426.07 277.66,426.78 276.78,427.66 276.07,428.69 275.51,429.88 275.12,431.23 274.88,432.73 274.80,434.40"/>
    </edge>
    <edge id=":B2_5" function="internal">
        <lane id=":B2_5_0" index="0" speed="13.89" length="28.80" shape="284.40,424.80 255.60,424.80"/>
        <lane id=":B2_5_1" index="1" speed="13.89" length="28.80" shape="284.40,421.60 255.60,421.60"/>
    </edge>
    <edge id=":B2_7" function="internal">
        <lane id=":B2_7_0" index="0" speed="10.65" length="5.84" shape="284.40,421.60 281.62,421.47 279.11,421.07 278.61,420.92"/>
    </edge>
    <edge id=":B2_17" function="internal">
        <lane id=":B2_17_0" index="0" speed="10.65" length="20.11" shape="278.61,420.92 276.86,420.41 274.88,419.48 273.16,418.29 271.71,416.84 270.52,415.12 269.59,413.14 268.93,410.89 268.53,408.38 268.40,405.60"/>
    </edge>
    <edge id=":B2_8" function="internal">
        <lane id=":B2_8_0" index="0" speed="8.36" length="15.57" shape="274.80,405.60 274.88,407.27 275.12,408.77 275.51,410.12 276.07,411.31 276.78,412.34 277.66,413.22 278.69,413.93 279.88,414.49 281.23,414.88 282.73,415.12 284.40,415.20"/>
    </edge>
    <edge id=":B2_9" function="internal">
        <lane id=":B2_9_0" index="0" speed="13.89" length="28.80" shape="274.80,405.60 274.80,434.40"/>
        <lane id=":B2_9_1" index="1" speed="13.89" length="28.80" shape="271.60,405.60 271.60,434.40"/>
    </edge>
    <edge id=":B2_11" function="internal">
        <lane id=":B2_11_0" index="0" speed="10.65" length="5.84" shape="271.60,405.60 271.47,408.38 271.07,410.89 270.92,411.39"/>
    </edge>
    <edge id=":B2_18" function="internal">
        <lane id=":B2_18_0" index="0" speed="10.65" length="20.11" shape="270.92,411.39 270.41,413.14 269.48,415.12 268.29,416.84 266.84,418.29 265.12,419.48 263.14,420.41 260.89,421.07 258.38,421.47 255.60,421.60"/>
    </edge>
    <edge id=":B2_12" function="internal">
        <lane id=":B2_12_0" index="0" speed="8.36" length="15.57" shape="255.60,415.20 257.27,415.12 258.77,414.88 260.12,414.49 261.31,413.93 262.34,413.22 263.22,412.34 263.93,411.31 264.49,410.12 264.88,408.77 265.12,407.27 265.20,405.60"/>
    </edge>
    <edge id=":B2_13" function="internal">
        <lane id=":B2_13_0" index="0" speed="13.89" length="28.80" shape="255.60,415.20 284.40,415.20"/>
        <lane id=":B2_13_1" index="1" speed="13.89" length="28.80" shape="255.60,418.40 284.40,418.40"/>
    </edge>
    <edge id=":B2_15" function="internal">
        <lane id=":B2_15_0" index="0" speed="10.65" length="5.84" shape="255.60,418.40 258.38,418.53 260.89,418.93 261.39,419.08"/>
    </edge>
    <edge id=":B2_19" function="internal">
        <lane id=":B2_19_0" index="0" speed="10.65" length="20.11" shape="261.39,419.08 263.14,419.59 265.12,420.52 266.84,421.71 268.29,423.16 269.48,424.88 270.41,426.86 271.07,429.11 271.47,431.62 271.60,434.40"/>
    </edge>
    <edge id=":C0_0" function="internal">
        <lane id=":C0_0_0" index="0" speed="8.36" length="15.57" shape="415.20,134.40 415.12,132.73 414.88,131.23 414.49,129.88 413.93,128.69 413.22,127.66 412.34,126.78 411.31,126.07 410.12,125.51 408.77,125.12 407.27,124.88 405.60,124.80"/>
    </edge>
    <edge id=":C0_1" function="internal">
        <lane id=":C0_1_0" index="0" speed="13.89" length="28.80" shape="415.20,134.40 415.20,105.60"/>
        <lane id=":C0_1_1" index="1" speed="13.89" length="28.80" shape="418.40,134.40 418.40,105.60"/>
    </edge>
    <edge id=":C0_3" function="internal">
        <lane id=":C0_3_0" index="0" speed="10.65" length="5.84" shape="418.40,134.40 418.53,131.62 418.93,129.11 419.08,128.61"/>
    </edge>
    <edge id=":C0_16" function="internal">
        <lane id=":C0_16_0" index="0" speed="10.65" length="20.11" shape="419.08,128.61 419.59,126.86 420.52,124.88 421.71,123.16 423.16,121.71 424.88,120.52 426.86,119.59 429.11,118.93 431.62,118.53 434.40,118.40"/>
    </edge>
    <edge id=":C0_4" function="internal">
        <lane id=":C0_4_0" index="0" speed="8.36" length="15.57" shape="434.40,124.80 432.73,124.88 431.23,125.12 429.88,125.51 428.69,126.07 427.66,126.78 426.78,127.66 426.07,128.69 425.51,129.88 425.12,131.23 424.88,132.73 424.80,134.40"/>
    </edge>
    <edge id=":C0_5" function="internal">
        <lane id=":C0_5_0" index="0" speed="13.89" length="28.80" shape="434.40,124.80 405.60,124.80"/>
        <lane id=":C0_5_1" index="1" speed="13.89" length="28.80" shape="434.40,121.60 405.60,121.60"/>
    </edge>
    <edge id=":C0_7" function="internal">
        <lane id=":C0_7_0" index="0" speed="10.65" length="5.84" shape="434.40,121.60 431.62,121.47 429.11,121.07 428.61,120.92"/>
    </edge>
    <edge id=":C0_17" function="internal">
        <lane id=":C0_17_0" index="0" speed="10.65" length="20.11" shape="428.61,120.92 426.86,120.41 424.88,119.48 423.16,118.29 421.71,116.84 420.52,115.12 419.59,113.14 418.93,110.89 418.53,108.38 418.40,105.60"/>
    </edge>
    <edge id=":C0_8" function="internal">
        <lane id=":C0_8_0" index="0" speed="8.36" length="15.57" shape="424.80,105.60 424.88,107.27 425.12,108.77 425.51,110.12 426.07,111.31 426.78,112.34 427.66,113.22 428.69,113.93 429.88,114.49 431.23,114.88 432.73,115.12 434.40,115.20"/>
    </edge>
    <edge id=":C0_9" function="internal">
        <lane id=":C0_9_0" index="0" speed="13.89" length="28.80" shape="424.80,105.60 424.80,134.40"/>
        <lane id=":C0_9_1" index="1" speed="13.89" length="28.80" shape="421.60,105.60 421.60,134.40"/>
    </edge>
    <edge id=":C0_11" function="internal">
        <lane id=":C0_11_0" index="0" speed="10.65" length="5.84" shape="421.60,105.60 421.47,108.38 421.07,110.89 420.92,111.39"/>
    </edge>
    <edge id=":C0_18" function="internal">
        <lane id=":C0_18_0" index="0" speed="10.65" length="20.11" shape="420.92,111.39 420.41,113.14 419.48,115.12 418.29,116.84 416.84,118.29 415.12,119.48 413.14,120.41 410.89,121.07 408.38,121.47 405.60,121.60"/>
    </edge>
    <edge id=":C0_12" function="internal">
        <lane id=":C0_12_0" index="0" speed="8.36" length="15.57" shape="405.60,115.20 407.27,115.12 408.77,114.88 410.12,114.49 411.31,113.93 412.34,113.22 413.22,112.34 413.93,111.31 414.49,110.12 414.88,108.77 415.12,107.27 415.20,105.60"/>
    </edge>
    <edge id=":C0_13" function="internal">
        <lane id=":C0_13_0" index="0" speed="13.89" length="28.80" shape="405.60,115.20 434.40,115.20"/>
        <lane id=":C0_13_1" index="1" speed="13.89" length="28.80" shape="405.60,118.40 434.40,118.40"/>
    </edge>
    <edge id=":C0_15" function="internal">
        <lane id=":C0_15_0" index="0" speed="10.65" length="5.84" shape="405.60,118.40 408.38,118.53 410.89,118.93 411.39,119.08"/>
    </edge>
    <edge id=":C0_19" function="internal">
        <lane id=":C0_19_0" index="0" speed="10.65" length="20.11" shape="411.39,119.08 413.14,119.59 415.12,120.52 416.84,121.71 418.29,123.16 419.48,124.88 420.41,126.86 421.07,129.11 421.47,131.62 421.60,134.40"/>
    </edge>
    <edge id=":C1_0" function="internal">
        <lane id=":C1_0_0" index="0" speed="8.36" length="15.57" shape="415.20,284.40 415.12,282.73 414.88,281.23 414.49,279.88 413.93,278.69 413.22,277.66 412.34,276.78 411.31,276.07 410.12,275.51 408.77,275.12 407.27,274.88 405.60,274.80"/>
    </edge>
    <edge id=":C1_1" function="internal">
        <lane id=":C1_1_0" index="0" speed="13.89" length="28.80" shape="415.20,284.40 415.20,255.60"/>
        <lane id=":C1_1_1" index="1" speed="13.89" length="28.80" shape="418.40,284.40 418.40,255.60"/>
    </edge>
    <edge id=":C1_3" function="internal">
        <lane id=":C1_3_0" index="0" speed="10.65" length="5.84" shape="418.40,284.40 418.53,281.62 418.93,279.11 419.08,278.61"/>
    </edge>
    <edge id=":C1_16" function="internal">
        <lane id=":C1_16_0" index="0" speed="10.65" length="20.11" shape="419.08,278.61 419.59,276.86 420.52,274.88 421.71,273.16 423.16,271.71 424.88,270.52 426.86,269.59 429.11,268.93 431.62,268.53 434.40,268.40"/>
    </edge>
    <edge id=":C1_4" function="internal">
        <lane id=":C1_4_0" index="0" speed="8.36" length="15.57" shape="434.40,274.80 432.73,274.88 431.23,275.12 429.88,275.51 428.69,276.07 427.66,276.78 426.78,277.66 426.07,278.69 425.51,279.88 425.12,281.23 424.88,282.73 424.80,284.40"/>
    </edge>
    <edge id=":C1_5" function="internal">
        <lane id=":C1_5_0" index="0" speed="13.89" length="28.80" shape="434.40,274.80 405.60,274.80"/>
        <lane id=":C1_5_1" index="1" speed="13.89" length="28.80" shape="434.40,271.60 405.60,271.60"/>
    </edge>
    <edge id=":C1_7" function="internal">
        <lane id=":C1_7_0" index="0" speed="10.65" length="5.84" shape="434.40,271.60 431.62,271.47 429.11,271.07 428.61,270.92"/>
    </edge>
    <edge id=":C1_17" function="internal">
        <lane id=":C1_17_0" index="0" speed="10.65" length="20.11" shape="428.61,270.92 426.86,270.41 424.88,269.48 423.16,268.29 421.71,266.84 420.52,265.12 419.59,263.14 418.93,260.89 418.53,258.38 418.40,255.60"/>
    </edge>
    <edge id=":C1_8" function="internal">
        <lane id=":C1_8_0" index="0" speed="8.36" length="15.57" shape="424.80,255.60 424.88,257.27 425.12,258.77 425.51,260.12 426.07,261.31 426.78,262.34 427.66,263.22 428.69,263.93 429.88,264.49 431.23,264.88 432.73,265.12 434.40,265.20"/>
    </edge>
    <edge id=":C1_9" function="internal">
        <lane id=":C1_9_0" index="0" speed="13.89" length="28.80" shape="424.80,255.60 424.80,284.40"/>
        <lane id=":C1_9_1" index="1" speed="13.89" length="28.80" shape="421.60,255.60 421.60,284.40"/>
    </edge>
    <edge id=":C1_11" function="internal">
        <lane id=":C1_11_0" index="0" speed="10.65" length="5.84" shape="421.60,255.60 421.47,258.38 421.07,260.89 420.92,261.39"/>
    </edge>
    <edge id=":C1_18" function="internal">
        <lane id=":C1_18_0" index="0" speed="10.65" length="20.11" shape="420.92,261.39 420.41,263.14 419.48,265.12 418.29,266.84 416.84,268.29 415.12,269.48 413.14,270.41 410.89,271.07 408.38,271.47 405.60,271.60"/>
    </edge>
    <edge id=":C1_12" function="internal">
        <lane id=":C1_12_0" index="0" speed="8.36" length="15.57" shape="405.60,265.20 407.27,265.12 408.77,264.88 410.12,264.49 411.31,263.93 412.34,263.22 413.22,262.34 413.93,261.31 414.49,260.12 414.88,258.77 415.12,257.27 415.20,255.60"/>
    </edge>
    <edge id=":C1_13" function="internal">
        <lane id=":C1_13_0" index="0" speed="13.89" length="28.80" shape="405.60,265.20 434.40,265.20"/>
        <lane id=":C1_13_1" index="1" speed="13.89" length="28.80" shape="405.60,268.40 434.40,268.40"/>
    </edge>
    <edge id=":C1_15" function="internal">
        <lane id=":C1_15_0" index="0" speed="10.65" length="5.84" shape="405.60,268.40 408.38,268.53 410.89,268.93 411.39,269.08"/>
    </edge>
    <edge id=":C1_19" function="internal">
        <lane id=":C1_19_0" index="0" speed="10.65" length="20.11" shape="411.39,269.08 413.14,269.59 415.12,270.52 416.84,271.71 418.29,273.16 419.48,274.88 420.41,276.86 421.07,279.11 421.47,281.62 421.60,284.40"/>
    </edge>
    <edge id=":C2_0" function="internal">
        <lane id=":C2_0_0" index="0" speed="8.36" length="15.57" shape="415.20,434.40 415.12,432.73 414.88,431.23 414.49,429.88 413.93,428.69 413.22,427.66 412.34,426.78 411.31,426.07 410.12,425.51 408.77,425.12 407.27,424.88 405.60,424.80"/>
    </edge>
    <edge id=":C2_1" function="internal">
        <lane id=":C2_1_0" index="0" speed="13.89" length="28.80" shape="415.20,434.40 415.20,405.60"/>
        <lane id=":C2_1_1" index="1" speed="13.89" length="28.80" shape="418.40,434.40 418.40,405.60"/>
    </edge>
    <edge id=":C2_3" function="internal">
        <lane id=":C2_3_0" index="0" speed="10.65" length="5.84" shape="418.40,434.40 418.53,431.62 418.93,429.11 419.08,428.61"/>
    </edge>
    <edge id=":C2_16" function="internal">
        <lane id=":C2_16_0" index="0" speed="10.65" length="20.11" shape="419.08,428.61 419.59,426.86 420.52,424.88 421.71,423.16 423.16,421.71 424.88,420.52 426.86,419.59 429.11,418.93 431.62,418.53 434.40,418.40"/>
    </edge>
    <edge id=":C2_4" function="internal">
        <lane id=":C2_4_0" index="0" speed="8.36" length="15.57" shape="434.40,424.80 432.73,424.88 431.23,425.12 429.88,425.51 428.69,426.07 427.66,426.78 426.78,427.66 426.07,428.69 425.51,429.88 425.12,431.23 424.88,432.73 424.80,434.40"/>
    </edge>
    <edge id=":C2_5" function="internal">
        <lane id=":C2_5_0" index="0" speed="13.89" length="28.80" shape="434.40,424.80 405.60,424.80"/>
        <lane id=":C2_5_1" index="1" speed="13.89" length="28.80" shape="434.40,421.60 405.60,421.60"/>
    </edge>
    <edge id=":C2_7" function="internal">
        <lane id=":C2_7_0" index="0" speed="10.65" length="5.84" shape="434.40,421.60 431.62,421.47 429.11,421.07 428.61,420.92"/>
    </edge>
    <edge id=":C2_17" function="internal">
        <lane id=":C2_17_0" index="0" speed="10.65" length="20.11" shape="428.61,420.92 426.86,420.41 424.88,419.48 423.16,418.29 421.71,416.84 420.52,415.12 419.59,413.14 418.93,410.89 418.53,408.38 418.40,405.60"/>
    </edge>
    <edge id=":C2_8" function="internal">
        <lane id=":C2_8_0" index="0" speed="8.36" length="15.57" shape="424.80,405.60 424.88,407.27 425.12,408.77 425.51,410.12 426.07,411.31 426.78,412.34 427.66,413.22 428.69,413.93 429.88,414.49 431.23,414.88 432.73,415.12 434.40,415.20"/>
    </edge>
    <edge id=":C2_9" function="internal">
        <lane id=":C2_9_0" index="0" speed="13.89" length="28.80" shape="424.80,405.60 424.80,434.40"/>
        <lane id=":C2_9_1" index="1" speed="13.89" length="28.80" shape="421.60,405.60 421.60,434.40"/>
    </edge>
    <edge id=":C2_11" function="internal">
        <lane id=":C2_11_0" index="0" speed="10.65" length="5.84" shape="421.60,405.60 421.47,408.38 421.07,410.89 420.92,411.39"/>
    </edge>
    <edge id=":C2_18" function="internal">
        <lane id=":C2_18_0" index="0" speed="10.65" length="20.11" shape="420.92,411.39 420.41,413.14 419.48,415.12 418.29,416.84 416.84,418.29 415.12,419.48 413.14,420.41 410.89,421.07 408.38,421.47 405.60,421.60"/>
    </edge>
    <edge id=":C2_12" function="internal">
        <lane id=":C2_12_0" index="0" speed="8.36" length="15.57" shape="405.60,415.20 407.27,415.12 408.77,414.88 410.12,414.49 411.31,413.93 412.34,413.22 413.22,412.34 413.93,411.31 414.49,410.12 414.88,408.77 415.12,407.27 415.20,405.60"/>
    </edge>
    <edge id=":C2_13" function="internal">
        <lane id=":C2_13_0" index="0" speed="13.89" length="28.80" shape="405.60,415.20 434.40,415.20"/>
        <lane id=":C2_13_1" index="1" speed="13.89" length="28.80" shape="405.60,418.40 434.40,418.40"/>
    </edge>
    <edge id=":C2_15" function="internal">
        <lane id=":C2_15_0" index="0" speed="10.65" length="5.84" shape="405.60,418.40 408.38,418.53 410.89,418.93 411.39,419.08"/>
    </edge>
    <edge id=":C2_19" function="internal">
        <lane id=":C2_19_0" index="0" speed="10.65" length="20.11" shape="411.39,419.08 413.14,419.59 415.12,420.52 416.84,421.71 418.29,423.16 419.48,424.88 420.41,426.86 421.07,429.11 421.47,431.62 421.60,434.40"/>
    </edge>

    <edge id="A0A1" from="A0" to="A1" priority="-1">
        <lane id="A0A1_0" index="0" speed="13.89" length="121.20" shape="124.80,134.40 124.80,255.60"/>
        <lane id="A0A1_1" index="1" speed="13.89" length="121.20" shape="121.60,134.40 121.60,255.60"/>
    </edge>
    <edge id="A0B0" from="A0" to="B0" priority="-1">
        <lane id="A0B0_0" index="0" speed="13.89" length="121.20" shape="134.40,115.20 255.60,115.20"/>
        <lane id="A0B0_1" index="1" speed="13.89" length="121.20" shape="134.40,118.40 255.60,118.40"/>
    </edge>
    <edge id="A0bottom0" from="A0" to="bottom0" priority="-1">
        <lane id="A0bottom0_0" index="0" speed="13.89" length="105.60" shape="115.20,105.60 115.20,0.00"/>
        <lane id="A0bottom0_1" index="1" speed="13.89" length="105.60" shape="118.40,105.60 118.40,0.00"/>
    </edge>
    <edge id="A0left0" from="A0" to="left0" priority="-1">
        <lane id="A0left0_0" index="0" speed="13.89" length="105.60" shape="105.60,124.80 0.00,124.80"/>
        <lane id="A0left0_1" index="1" speed="13.89" length="105.60" shape="105.60,121.60 0.00,121.60"/>
    </edge>
    <edge id="A1A0" from="A1" to="A0" priority="-1">
        <lane id="A1A0_0" index="0" speed="13.89" length="121.20" shape="115.20,255.60 115.20,134.40"/>
        <lane id="A1A0_1" index="1" speed="13.89" length="121.20" shape="118.40,255.60 118.40,134.40"/>
    </edge>
    <edge id="A1A2" from="A1" to="A2" priority="-1">
        <lane id="A1A2_0" index="0" speed="13.89" length="121.20" shape="124.80,284.40 124.80,405.60"/>
        <lane id="A1A2_1" index="1" speed="13.89" length="121.20" shape="121.60,284.40 121.60,405.60"/>
    </edge>
    <edge id="A1B1" from="A1" to="B1" priority="-1">
        <lane id="A1B1_0" index="0" speed="13.89" length="121.20" shape="134.40,265.20 255.60,265.20"/>
        <lane id="A1B1_1" index="1" speed="13.89" length="121.20" shape="134.40,268.40 255.60,268.40"/>
    </edge>
    <edge id="A1left1" from="A1" to="left1" priority="-1">
        <lane id="A1left1_0" index="0" speed="13.89" length="105.60" shape="105.60,274.80 0.00,274.80"/>
        <lane id="A1left1_1" index="1" speed="13.89" length="105.60" shape="105.60,271.60 0.00,271.60"/>
    </edge>
    <edge id="A2A1" from="A2" to="A1" priority="-1">
        <lane id="A2A1_0" index="0" speed="13.89" length="121.20" shape="115.20,405.60 115.20,284.40"/>
        <lane id="A2A1_1" index="1" speed="13.89" length="121.20" shape="118.40,405.60 118.40,284.40"/>
    </edge>
    <edge id="A2B2" from="A2" to="B2" priority="-1">
        <lane id="A2B2_0" index="0" speed="13.89" length="121.20" shape="134.40,415.20 255.60,415.20"/>
        <lane id="A2B2_1" index="1" speed="13.89" length="121.20" shape="134.40,418.40 255.60,418.40"/>
    </edge>
    <edge id="A2left2" from="A2" to="left2" priority="-1">
        <lane id="A2left2_0" index="0" speed="13.89" length="105.60" shape="105.60,424.80 0.00,424.80"/>
        <lane id="A2left2_1" index="1" speed="13.89" length="105.60" shape="105.60,421.60 0.00,421.60"/>
    </edge>
    <edge id="A2top0" from="A2" to="top0" priority="-1">
        <lane id="A2top0_0" index="0" speed="13.89" length="105.60" shape="124.80,434.40 124.80,540.00"/>
        <lane id="A2top0_1" index="1" speed="13.89" length="105.60" shape="121.60,434.40 121.60,540.00"/>
    </edge>
    <edge id="B0A0" from="B0" to="A0" priority="-1">
        <lane id="B0A0_0" index="0" speed="13.89" length="121.20" shape="255.60,124.80 134.40,124.80"/>
        <lane id="B0A0_1" index="1" speed="13.89" length="121.20" shape="255.60,121.60 134.40,121.60"/>
    </edge>
    <edge id="B0B1" from="B0" to="B1" priority="-1">
        <lane id="B0B1_0" index="0" speed="13.89" length="121.20" shape="274.80,134.40 274.80,255.60"/>
        <lane id="B0B1_1" index="1" speed="13.89" length="121.20" shape="271.60,134.40 271.60,255.60"/>
    </edge>
    <edge id="B0C0" from="B0" to="C0" priority="-1">
        <lane id="B0C0_0" index="0" speed="13.89" length="121.20" shape="284.40,115.20 405.60,115.20"/>
        <lane id="B0C0_1" index="1" speed="13.89" length="121.20" shape="284.40,118.40 405.60,118.40"/>
    </edge>
    <edge id="B0bottom1" from="B0" to="bottom1" priority="-1">
        <lane id="B0bottom1_0" index="0" speed="13.89" length="105.60" shape="265.20,105.60 265.20,0.00"/>
        <lane id="B0bottom1_1" index="1" speed="13.89" length="105.60" shape="268.40,105.60 268.40,0.00"/>
    </edge>
    <edge id="B1A1" from="B1" to="A1" priority="-1">
        <lane id="B1A1_0" index="0" speed="13.89" length="121.20" shape="255.60,274.80 134.40,274.80"/>
        <lane id="B1A1_1" index="1" speed="13.89" length="121.20" shape="255.60,271.60 134.40,271.60"/>
    </edge>
    <edge id="B1B0" from="B1" to="B0" priority="-1">
        <lane id="B1B0_0" index="0" speed="13.89" length="121.20" shape="265.20,255.60 265.20,134.40"/>
        <lane id="B1B0_1" index="1" speed="13.89" length="121.20" shape="268.40,255.60 268.40,134.40"/>
    </edge>
    <edge id="B1B2" from="B1" to="B2" priority="-1">
        <lane id="B1B2_0" index="0" speed="13.89" length="121.20" shape="274.80,284.40 274.80,405.60"/>
        <lane id="B1B2_1" index="1" speed="13.89" length="121.20" shape="271.60,284.40 271.60,405.60"/>
    </edge>
    <edge id="B1C1" from="B1" to="C1" priority="-1">
        <lane id="B1C1_0" index="0" speed="13.89" length="121.20" shape="284.40,265.20 405.60,265.20"/>
        <lane id="B1C1_1" index="1" speed="13.89" length="121.20" shape="284.40,268.40 405.60,268.40"/>
    </edge>
    <edge id="B2A2" from="B2" to="A2" priority="-1">
        <lane id="B2A2_0" index="0" speed="13.89" length="121.20" shape="255.60,424.80 134.40,424.80"/>
        <lane id="B2A2_1" index="1" speed="13.89" length="121.20" shape="255.60,421.60 134.40,421.60"/>
    </edge>
    <edge id="B2B1" from="B2" to="B1" priority="-1">
        <lane id="B2B1_0" index="0" speed="13.89" length="121.20" shape="265.20,405.60 265.20,284.40"/>
        <lane id="B2B1_1" index="1" speed="13.89" length="121.20" shape="268.40,405.60 268.40,284.40"/>
    </edge>
    <edge id="B2C2" from="B2" to="C2" priority="-1">
        <lane id="B2C2_0" index="0" speed="13.89" length="121.20" shape="284.40,415.20 405.60,415.20"/>
        <lane id="B2C2_1" index="1" speed="13.89" length="121.20" shape="284.40,418.40 405.60,418.40"/>
    </edge>
    <edge id="B2top1" from="B2" to="top1" priority="-1">
        <lane id="B2top1_0" index="0" speed="13.89" length="105.60" shape="274.80,434.40 274.80,540.00"/>
        <lane id="B2top1_1" index="1" speed="13.89" length="105.60" shape="271.60,434.40 271.60,540.00"/>
    </edge>
    <edge id="C0B0" from="C0" to="B0" priority="-1">
        <lane id="C0B0_0" index="0" speed="13.89" length="121.20" shape="405.60,124.80 284.40,124.80"/>
        <lane id="C0B0_1" index="1" speed="13.89" length="121.20" shape="405.60,121.60 284.40,121.60"/>
    </edge>
    <edge id="C0C1" from="C0" to="C1" priority="-1">
        <lane id="C0C1_0" index="0" speed="13.89" length="121.20" shape="424.80,134.40 424.80,255.60"/>
        <lane id="C0C1_1" index="1" speed="13.89" length="121.20" shape="421.60,134.40 421.60,255.60"/>
    </edge>
    <edge id="C0bottom2" from="C0" to="bottom2" priority="-1">
        <lane id="C0bottom2_0" index="0" speed="13.89" length="105.60" shape="415.20,105.60 415.20,0.00"/>
        <lane id="C0bottom2_1" index="1" speed="13.89" length="105.60" shape="418.40,105.60 418.40,0.00"/>
    </edge>
    <edge id="C0right0" from="C0" to="right0" priority="-1">
        <lane id="C0right0_0" index="0" speed="13.89" length="105.60" shape="434.40,115.20 540.00,115.20"/>
        <lane id="C0right0_1" index="1" speed="13.89" length="105.60" shape="434.40,118.40 540.00,118.40"/>
    </edge>
    <edge id="C1B1" from="C1" to="B1" priority="-1">
        <lane id="C1B1_0" index="0" speed="13.89" length="121.20" shape="405.60,274.80 284.40,274.80"/>
        <lane id="C1B1_1" index="1" speed="13.89" length="121.20" shape="405.60,271.60 284.40,271.60"/>
    </edge>
    <edge id="C1C0" from="C1" to="C0" priority="-1">
        <lane id="C1C0_0" index="0" speed="13.89" length="121.20" shape="415.20,255.60 415.20,134.40"/>
        <lane id="C1C0_1" index="1" speed="13.89" length="121.20" shape="418.40,255.60 418.40,134.40"/>
    </edge>
    <edge id="C1C2" from="C1" to="C2" priority="-1">
        <lane id="C1C2_0" index="0" speed="13.89" length="121.20" shape="424.80,284.40 424.80,405.60"/>
        <lane id="C1C2_1" index="1" speed="13.89" length="121.20" shape="421.60,284.40 421.60,405.60"/>
    </edge>
    <edge id="C1right1" from="C1" to="right1" priority="-1">
        <lane id="C1right1_0" index="0" speed="13.89" length="105.60" shape="434.40,265.20 540.00,265.20"/>
        <lane id="C1right1_1" index="1" speed="13.89" length="105.60" shape="434.40,268.40 540.00,268.40"/>
    </edge>
    <edge id="C2B2" from="C2" to="B2" priority="-1">
        <lane id="C2B2_0" index="0" speed="13.89" length="121.20" shape="405.60,424.80 284.40,424.80"/>
        <lane id="C2B2_1" index="1" speed="13.89" length="121.20" shape="405.60,421.60 284.40,421.60"/>
    </edge>
    <edge id="C2C1" from="C2" to="C1" priority="-1">
        <lane id="C2C1_0" index="0" speed="13.89" length="121.20" shape="415.20,405.60 415.20,284.40"/>
        <lane id="C2C1_1" index="1" speed="13.89" length="121.20" shape="418.40,405.60 418.40,284.40"/>
    </edge>
    <edge id="C2right2" from="C2" to="right2" priority="-1">
        <lane id="C2right2_0" index="0" speed="13.89" length="105.60" shape="434.40,415.20 540.00,415.20"/>
        <lane id="C2right2_1" index="1" speed="13.89" length="105.60" shape="434.40,418.40 540.00,418.40"/>
    </edge>
    <edge id="C2top2" from="C2" to="top2" priority="-1">
        <lane id="C2top2_0" index="0" speed="13.89" length="105.60" shape="424.80,434.40 424.80,540.00"/>
        <lane id="C2top2_1" index="1" speed="13.89" length="105.60" shape="421.60,434.40 421.60,540.00"/>
    </edge>
    <edge id="bottom0A0" from="bottom0" to="A0" priority="-1">
        <lane id="bottom0A0_0" index="0" speed="13.89" length="105.60" shape="124.80,0.00 124.80,105.60"/>
        <lane id="bottom0A0_1" index="1" speed="13.89" length="105.60" shape="121.60,0.00 121.60,105.60"/>
    </edge>
    <edge id="bottom1B0" from="bottom1" to="B0" priority="-1">
        <lane id="bottom1B0_0" index="0" speed="13.89" length="105.60" shape="274.80,0.00 274.80,105.60"/>
        <lane id="bottom1B0_1" index="1" speed="13.89" length="105.60" shape="271.60,0.00 271.60,105.60"/>
    </edge>
    <edge id="bottom2C0" from="bottom2" to="C0" priority="-1">
        <lane id="bottom2C0_0" index="0" speed="13.89" length="105.60" shape="424.80,0.00 424.80,105.60"/>
        <lane id="bottom2C0_1" index="1" speed="13.89" length="105.60" shape="421.60,0.00 421.60,105.60"/>
    </edge>
    <edge id="left0A0" from="left0" to="A0" priority="-1">
        <lane id="left0A0_0" index="0" speed="13.89" length="105.60" shape="0.00,115.20 105.60,115.20"/>
        <lane id="left0A0_1" index="1" speed="13.89" length="105.60" shape="0.00,118.40 105.60,118.40"/>
    </edge>
    <edge id="left1A1" from="left1" to="A1" priority="-1">
        <lane id="left1A1_0" index="0" speed="13.89" length="105.60" shape="0.00,265.20 105.60,265.20"/>
        <lane id="left1A1_1" index="1" speed="13.89" length="105.60" shape="0.00,268.40 105.60,268.40"/>
    </edge>
    <edge id="left2A2" from="left2" to="A2" priority="-1">
        <lane id="left2A2_0" index="0" speed="13.89" length="105.60" shape="0.00,415.20 105.60,415.20"/>
        <lane id="left2A2_1" index="1" speed="13.89" length="105.60" shape="0.00,418.40 105.60,418.40"/>
    </edge>
    <edge id="right0C0" from="right0" to="C0" priority="-1">
        <lane id="right0C0_0" index="0" speed="13.89" length="105.60" shape="540.00,124.80 434.40,124.80"/>
        <lane id="right0C0_1" index="1" speed="13.89" length="105.60" shape="540.00,121.60 434.40,121.60"/>
    </edge>
    <edge id="right1C1" from="right1" to="C1" priority="-1">
        <lane id="right1C1_0" index="0" speed="13.89" length="105.60" shape="540.00,274.80 434.40,274.80"/>
        <lane id="right1C1_1" index="1" speed="13.89" length="105.60" shape="540.00,271.60 434.40,271.60"/>
    </edge>
    <edge id="right2C2" from="right2" to="C2" priority="-1">
        <lane id="right2C2_0" index="0" speed="13.89" length="105.60" shape="540.00,424.80 434.40,424.80"/>
        <lane id="right2C2_1" index="1" speed="13.89" length="105.60" shape="540.00,421.60 434.40,421.60"/>
    </edge>
    <edge id="top0A2" from="top0" to="A2" priority="-1">
        <lane id="top0A2_0" index="0" speed="13.89" length="105.60" shape="115.20,540.00 115.20,434.40"/>
        <lane id="top0A2_1" index="1" speed="13.89" length="105.60" shape="118.40,540.00 118.40,434.40"/>
    </edge>
    <edge id="top1B2" from="top1" to="B2" priority="-1">
        <lane id="top1B2_0" index="0" speed="13.89" length="105.60" shape="265.20,540.00 265.20,434.40"/>
        <lane id="top1B2_1" index="1" speed="13.89" length="105.60" shape="268.40,540.00 268.40,434.40"/>
    </edge>
    <edge id="top2C2" from="top2" to="C2" priority="-1">
        <lane id="top2C2_0" index="0" speed="13.89" length="105.60" shape="415.20,540.00 415.20,434.40"/>
        <lane id="top2C2_1" index="1" speed="13.89" length="105.60" shape="418.40,540.00 418.40,434.40"/>
    </edge>

    <tlLogic id="A0" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="A1" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="A2" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="B0" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="B1" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="B2" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="C0" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="C1" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>
    <tlLogic id="C2" type="static" programID="0" offset="0">
        <phase duration="27" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="27" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="3"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>

    <junction id="A0" type="traffic_light" x="120.00" y="120.00" incLanes="A1A0_0 A1A0_1 B0A0_0 B0A0_1 bottom0A0_0 bottom0A0_1 left0A0_0 left0A0_1" intLanes=":A0_0_0 :A0_1_0 :A0_1_1 :A0_16_0 :A0_4_0 :A0_5_0 :A0_5_1 :A0_17_0 :A0_8_0 :A0_9_0 :A0_9_1 :A0_18_0 :A0_12_0 :A0_13_0 :A0_13_1 :A0_19_0" shape="113.60,134.40 126.40,134.40 126.80,131.24 127.29,129.96 127.98,128.87 128.87,127.98 129.96,127.29 131.24,126.80 132.72,126.50 134.40,126.40 134.40,113.60 131.24,113.20 129.96,112.71 128.87,112.02 127.98,111.13 127.29,110.04 126.80,108.76 126.50,107.28 126.40,105.60 113.60,105.60 113.20,108.76 112.71,110.04 112.02,111.13 111.13,112.02 110.04,112.71 108.76,113.20 107.28,113.50 105.60,113.60 105.60,126.40 108.76,126.80 110.04,127.29 111.13,127.98 112.02,128.87 112.71,129.96 113.20,131.24 113.50,132.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="A1" type="traffic_light" x="120.00" y="270.00" incLanes="A2A1_0 A2A1_1 B1A1_0 B1A1_1 A0A1_0 A0A1_1 left1A1_0 left1A1_1" intLanes=":A1_0_0 :A1_1_0 :A1_1_1 :A1_16_0 :A1_4_0 :A1_5_0 :A1_5_1 :A1_17_0 :A1_8_0 :A1_9_0 :A1_9_1 :A1_18_0 :A1_12_0 :A1_13_0 :A1_13_1 :A1_19_0" shape="113.60,284.40 126.40,284.40 126.80,281.24 127.29,279.96 127.98,278.87 128.87,277.98 129.96,277.29 131.24,276.80 132.72,276.50 134.40,276.40 134.40,263.60 131.24,263.20 129.96,262.71 128.87,262.02 127.98,261.13 127.29,260.04 126.80,258.76 126.50,257.28 126.40,255.60 113.60,255.60 113.20,258.76 112.71,260.04 112.02,261.13 111.13,262.02 110.04,262.71 108.76,263.20 107.28,263.50 105.60,263.60 105.60,276.40 108.76,276.80 110.04,277.29 111.13,277.98 112.02,278.87 112.71,279.96 113.20,281.24 113.50,282.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="A2" type="traffic_light" x="120.00" y="420.00" incLanes="top0A2_0 top0A2_1 B2A2_0 B2A2_1 A1A2_0 A1A2_1 left2A2_0 left2A2_1" intLanes=":A2_0_0 :A2_1_0 :A2_1_1 :A2_16_0 :A2_4_0 :A2_5_0 :A2_5_1 :A2_17_0 :A2_8_0 :A2_9_0 :A2_9_1 :A2_18_0 :A2_12_0 :A2_13_0 :A2_13_1 :A2_19_0" shape="113.60,434.40 126.40,434.40 126.80,431.24 127.29,429.96 127.98,428.87 128.87,427.98 129.96,427.29 131.24,426.80 132.72,426.50 134.40,426.40 134.40,413.60 131.24,413.20 129.96,412.71 128.87,412.02 127.98,411.13 127.29,410.04 126.80,408.76 126.50,407.28 126.40,405.60 113.60,405.60 113.20,408.76 112.71,410.04 112.02,411.13 111.13,412.02 110.04,412.71 108.76,413.20 107.28,413.50 105.60,413.60 105.60,426.40 108.76,426.80 110.04,427.29 111.13,427.98 112.02,428.87 112.71,429.96 113.20,431.24 113.50,432.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="B0" type="traffic_light" x="270.00" y="120.00" incLanes="B1B0_0 B1B0_1 C0B0_0 C0B0_1 bottom1B0_0 bottom1B0_1 A0B0_0 A0B0_1" intLanes=":B0_0_0 :B0_1_0 :B0_1_1 :B0_16_0 :B0_4_0 :B0_5_0 :B0_5_1 :B0_17_0 :B0_8_0 :B0_9_0 :B0_9_1 :B0_18_0 :B0_12_0 :B0_13_0 :B0_13_1 :B0_19_0" shape="263.60,134.40 276.40,134.40 276.80,131.24 277.29,129.96 277.98,128.87 278.87,127.98 279.96,127.29 281.24,126.80 282.72,126.50 284.40,126.40 284.40,113.60 281.24,113.20 279.96,112.71 278.87,112.02 277.98,111.13 277.29,110.04 276.80,108.76 276.50,107.28 276.40,105.60 263.60,105.60 263.20,108.76 262.71,110.04 262.02,111.13 261.13,112.02 260.04,112.71 258.76,113.20 257.28,113.50 255.60,113.60 255.60,126.40 258.76,126.80 260.04,127.29 261.13,127.98 262.02,128.87 262.71,129.96 263.20,131.24 263.50,132.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="B1" type="traffic_light" x="270.00" y="270.00" incLanes="B2B1_0 B2B1_1 C1B1_0 C1B1_1 B0B1_0 B0B1_1 A1B1_0 A1B1_1" intLanes=":B1_0_0 :B1_1_0 :B1_1_1 :B1_16_0 :B1_4_0 :B1_5_0 :B1_5_1 :B1_17_0 :B1_8_0 :B1_9_0 :B1_9_1 :B1_18_0 :B1_12_0 :B1_13_0 :B1_13_1 :B1_19_0" shape="263.60,284.40 276.40,284.40 276.80,281.24 277.29,279.96 277.98,278.87 278.87,277.98 279.96,277.29 281.24,276.80 282.72,276.50 284.40,276.40 284.40,263.60 281.24,263.20 279.96,262.71 278.87,262.02 277.98,261.13 277.29,260.04 276.80,258.76 276.50,257.28 276.40,255.60 263.60,255.60 263.20,258.76 262.71,260.04 262.02,261.13 261.13,262.02 260.04,262.71 258.76,263.20 257.28,263.50 255.60,263.60 255.60,276.40 258.76,276.80 260.04,277.29 261.13,277.98 262.02,278.87 262.71,279.96 263.20,281.24 263.50,282.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="B2" type="traffic_light" x="270.00" y="420.00" incLanes="top1B2_0 top1B2_1 C2B2_0 C2B2_1 B1B2_0 B1B2_1 A2B2_0 A2B2_1" intLanes=":B2_0_0 :B2_1_0 :B2_1_1 :B2_16_0 :B2_4_0 :B2_5_0 :B2_5_1 :B2_17_0 :B2_8_0 :B2_9_0 :B2_9_1 :B2_18_0 :B2_12_0 :B2_13_0 :B2_13_1 :B2_19_0" shape="263.60,434.40 276.40,434.40 276.80,431.24 277.29,429.96 277.98,428.87 278.87,427.98 279.96,427.29 281.24,426.80 282.72,426.50 284.40,426.40 284.40,413.60 281.24,413.20 279.96,412.71 278.87,412.02 277.98,411.13 277.29,410.04 276.80,408.76 276.50,407.28 276.40,405.60 263.60,405.60 263.20,408.76 262.71,410.04 262.02,411.13 261.13,412.02 260.04,412.71 258.76,413.20 257.28,413.50 255.60,413.60 255.60,426.40 258.76,426.80 260.04,427.29 261.13,427.98 262.02,428.87 262.71,429.96 263.20,431.24 263.50,432.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="C0" type="traffic_light" x="420.00" y="120.00" incLanes="C1C0_0 C1C0_1 right0C0_0 right0C0_1 bottom2C0_0 bottom2C0_1 B0C0_0 B0C0_1" intLanes=":C0_0_0 :C0_1_0 :C0_1_1 :C0_16_0 :C0_4_0 :C0_5_0 :C0_5_1 :C0_17_0 :C0_8_0 :C0_9_0 :C0_9_1 :C0_18_0 :C0_12_0 :C0_13_0 :C0_13_1 :C0_19_0" shape="413.60,134.40 426.40,134.40 426.80,131.24 427.29,129.96 427.98,128.87 428.87,127.98 429.96,127.29 431.24,126.80 432.72,126.50 434.40,126.40 434.40,113.60 431.24,113.20 429.96,112.71 428.87,112.02 427.98,111.13 427.29,110.04 426.80,108.76 426.50,107.28 426.40,105.60 413.60,105.60 413.20,108.76 412.71,110.04 412.02,111.13 411.13,112.02 410.04,112.71 408.76,113.20 407.28,113.50 405.60,113.60 405.60,126.40 408.76,126.80 410.04,127.29 411.13,127.98 412.02,128.87 412.71,129.96 413.20,131.24 413.50,132.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="C1" type="traffic_light" x="420.00" y="270.00" incLanes="C2C1_0 C2C1_1 right1C1_0 right1C1_1 C0C1_0 C0C1_1 B1C1_0 B1C1_1" intLanes=":C1_0_0 :C1_1_0 :C1_1_1 :C1_16_0 :C1_4_0 :C1_5_0 :C1_5_1 :C1_17_0 :C1_8_0 :C1_9_0 :C1_9_1 :C1_18_0 :C1_12_0 :C1_13_0 :C1_13_1 :C1_19_0" shape="413.60,284.40 426.40,284.40 426.80,281.24 427.29,279.96 427.98,278.87 428.87,277.98 429.96,277.29 431.24,276.80 432.72,276.50 434.40,276.40 434.40,263.60 431.24,263.20 429.96,262.71 428.87,262.02 427.98,261.13 427.29,260.04 426.80,258.76 426.50,257.28 426.40,255.60 413.60,255.60 413.20,258.76 412.71,260.04 412.02,261.13 411.13,262.02 410.04,262.71 408.76,263.20 407.28,263.50 405.60,263.60 405.60,276.40 408.76,276.80 410.04,277.29 411.13,277.98 412.02,278.87 412.71,279.96 413.20,281.24 413.50,282.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="C2" type="traffic_light" x="420.00" y="420.00" incLanes="top2C2_0 top2C2_1 right2C2_0 right2C2_1 C1C2_0 C1C2_1 B2C2_0 B2C2_1" intLanes=":C2_0_0 :C2_1_0 :C2_1_1 :C2_16_0 :C2_4_0 :C2_5_0 :C2_5_1 :C2_17_0 :C2_8_0 :C2_9_0 :C2_9_1 :C2_18_0 :C2_12_0 :C2_13_0 :C2_13_1 :C2_19_0" shape="413.60,434.40 426.40,434.40 426.80,431.24 427.29,429.96 427.98,428.87 428.87,427.98 429.96,427.29 431.24,426.80 432.72,426.50 434.40,426.40 434.40,413.60 431.24,413.20 429.96,412.71 428.87,412.02 427.98,411.13 427.29,410.04 426.80,408.76 426.50,407.28 426.40,405.60 413.60,405.60 413.20,408.76 412.71,410.04 412.02,411.13 411.13,412.02 410.04,412.71 408.76,413.20 407.28,413.50 405.60,413.60 405.60,426.40 408.76,426.80 410.04,427.29 411.13,427.98 412.02,428.87 412.71,429.96 413.20,431.24 413.50,432.72" radius="8.00">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="bottom0" type="dead_end" x="120.00" y="0.00" incLanes="A0bottom0_0 A0bottom0_1" intLanes="" shape="120.00,0.00 113.60,0.00 120.00,0.00" fringe="outer"/>
    <junction id="bottom1" type="dead_end" x="270.00" y="0.00" incLanes="B0bottom1_0 B0bottom1_1" intLanes="" shape="270.00,0.00 263.60,0.00 270.00,0.00" fringe="outer"/>
    <junction id="bottom2" type="dead_end" x="420.00" y="0.00" incLanes="C0bottom2_0 C0bottom2_1" intLanes="" shape="420.00,0.00 413.60,0.00 420.00,0.00" fringe="outer"/>
    <junction id="left0" type="dead_end" x="0.00" y="120.00" incLanes="A0left0_0 A0left0_1" intLanes="" shape="0.00,120.00 0.00,126.40 0.00,120.00" fringe="outer"/>
    <junction id="left1" type="dead_end" x="0.00" y="270.00" incLanes="A1left1_0 A1left1_1" intLanes="" shape="0.00,270.00 0.00,276.40 0.00,270.00" fringe="outer"/>
    <junction id="left2" type="dead_end" x="0.00" y="420.00" incLanes="A2left2_0 A2left2_1" intLanes="" shape="0.00,420.00 0.00,426.40 0.00,420.00" fringe="outer"/>
    <junction id="right0" type="dead_end" x="540.00" y="120.00" incLanes="C0right0_0 C0right0_1" intLanes="" shape="540.00,120.00 540.00,113.60 540.00,120.00" fringe="outer"/>
    <junction id="right1" type="dead_end" x="540.00" y="270.00" incLanes="C1right1_0 C1right1_1" intLanes="" shape="540.00,270.00 540.00,263.60 540.00,270.00" fringe="outer"/>
    <junction id="right2" type="dead_end" x="540.00" y="420.00" incLanes="C2right2_0 C2right2_1" intLanes="" shape="540.00,420.00 540.00,413.60 540.00,420.00" fringe="outer"/>
    <junction id="top0" type="dead_end" x="120.00" y="540.00" incLanes="A2top0_0 A2top0_1" intLanes="" shape="120.00,540.00 126.40,540.00 120.00,540.00" fringe="outer"/>
    <junction id="top1" type="dead_end" x="270.00" y="540.00" incLanes="B2top1_0 B2top1_1" intLanes="" shape="270.00,540.00 276.40,540.00 270.00,540.00" fringe="outer"/>
    <junction id="top2" type="dead_end" x="420.00" y="540.00" incLanes="C2top2_0 C2top2_1" intLanes="" shape="420.00,540.00 426.40,540.00 420.00,540.00" fringe="outer"/>

    <junction id=":A0_16_0" type="internal" x="119.08" y="128.61" incLanes=":A0_3_0 bottom0A0_0 bottom0A0_1" intLanes=":A0_5_0 :A0_5_1 :A0_7_0 :A0_8_0 :A0_9_0 :A0_9_1 :A0_13_0 :A0_13_1 :A0_15_0"/>
    <junction id=":A0_17_0" type="internal" x="128.61" y="120.92" incLanes=":A0_7_0 left0A0_0 left0A0_1" intLanes=":A0_1_0 :A0_1_1 :A0_3_0 :A0_9_0 :A0_9_1 :A0_11_0 :A0_12_0 :A0_13_0 :A0_13_1"/>
    <junction id=":A0_18_0" type="internal" x="120.92" y="111.39" incLanes=":A0_11_0 A1A0_0 A1A0_1" intLanes=":A0_0_0 :A0_1_0 :A0_1_1 :A0_5_0 :A0_5_1 :A0_7_0 :A0_13_0 :A0_13_1 :A0_15_0"/>
    <junction id=":A0_19_0" type="internal" x="111.39" y="119.08" incLanes=":A0_15_0 B0A0_0 B0A0_1" intLanes=":A0_1_0 :A0_1_1 :A0_3_0 :A0_4_0 :A0_5_0 :A0_5_1 :A0_9_0 :A0_9_1 :A0_11_0"/>
    <junction id=":A1_16_0" type="internal" x="119.08" y="278.61" incLanes=":A1_3_0 A0A1_0 A0A1_1" intLanes=":A1_5_0 :A1_5_1 :A1_7_0 :A1_8_0 :A1_9_0 :A1_9_1 :A1_13_0 :A1_13_1 :A1_15_0"/>
    <junction id=":A1_17_0" type="internal" x="128.61" y="270.92" incLanes=":A1_7_0 left1A1_0 left1A1_1" intLanes=":A1_1_0 :A1_1_1 :A1_3_0 :A1_9_0 :A1_9_1 :A1_11_0 :A1_12_0 :A1_13_0 :A1_13_1"/>
    <junction id=":A1_18_0" type="internal" x="120.92" y="261.39" incLanes=":A1_11_0 A2A1_0 A2A1_1" intLanes=":A1_0_0 :A1_1_0 :A1_1_1 :A1_5_0 :A1_5_1 :A1_7_0 :A1_13_0 :A1_13_1 :A1_15_0"/>
    <junction id=":A1_19_0" type="internal" x="111.39" y="269.08" incLanes=":A1_15_0 B1A1_0 B1A1_1" intLanes=":A1_1_0 :A1_1_1 :A1_3_0 :A1_4_0 :A1_5_0 :A1_5_1 :A1_9_0 :A1_9_1 :A1_11_0"/>
    <junction id=":A2_16_0" type="internal" x="119.08" y="428.61" incLanes=":A2_3_0 A1A2_0 A1A2_1" intLanes=":A2_5_0 :A2_5_1 :A2_7_0 :A2_8_0 :A2_9_0 :A2_9_1 :A2_13_0 :A2_13_1 :A2_15_0"/>
    <junction id=":A2_17_0" type="internal" x="128.61" y="420.92" incLanes=":A2_7_0 left2A2_0 left2A2_1" intLanes=":A2_1_0 :A2_1_1 :A2_3_0 :A2_9_0 :A2_9_1 :A2_11_0 :A2_12_0 :A2_13_0 :A2_13_1"/>
    <junction id=":A2_18_0" type="internal" x="120.92" y="411.39" incLanes=":A2_11_0 top0A2_0 top0A2_1" intLanes=":A2_0_0 :A2_1_0 :A2_1_1 :A2_5_0 :A2_5_1 :A2_7_0 :A2_13_0 :A2_13_1 :A2_15_0"/>
    <junction id=":A2_19_0" type="internal" x="111.39" y="419.08" incLanes=":A2_15_0 B2A2_0 B2A2_1" intLanes=":A2_1_0 :A2_1_1 :A2_3_0 :A2_4_0 :A2_5_0 :A2_5_1 :A2_9_0 :A2_9_1 :A2_11_0"/>
    <junction id=":B0_16_0" type="internal" x="269.08" y="128.61" incLanes=":B0_3_0 bottom1B0_0 bottom1B0_1" intLanes=":B0_5_0 :B0_5_1 :B0_7_0 :B0_8_0 :B0_9_0 :B0_9_1 :B0_13_0 :B0_13_1 :B0_15_0"/>
    <junction id=":B0_17_0" type="internal" x="278.61" y="120.92" incLanes=":B0_7_0 A0B0_0 A0B0_1" intLanes=":B0_1_0 :B0_1_1 :B0_3_0 :B0_9_0 :B0_9_1 :B0_11_0 :B0_12_0 :B0_13_0 :B0_13_1"/>
    <junction id=":B0_18_0" type="internal" x="270.92" y="111.39" incLanes=":B0_11_0 B1B0_0 B1B0_1" intLanes=":B0_0_0 :B0_1_0 :B0_1_1 :B0_5_0 :B0_5_1 :B0_7_0 :B0_13_0 :B0_13_1 :B0_15_0"/>
    <junction id=":B0_19_0" type="internal" x="261.39" y="119.08" incLanes=":B0_15_0 C0B0_0 C0B0_1" intLanes=":B0_1_0 :B0_1_1 :B0_3_0 :B0_4_0 :B0_5_0 :B0_5_1 :B0_9_0 :B0_9_1 :B0_11_0"/>
    <junction id=":B1_16_0" type="internal" x="269.08" y="278.61" incLanes=":B1_3_0 B0B1_0 B0B1_1" intLanes=":B1_5_0 :B1_5_1 :B1_7_0 :B1_8_0 :B1_9_0 :B1_9_1 :B1_13_0 :B1_13_1 :B1_15_0"/>
    <junction id=":B1_17_0" type="internal" x="278.61" y="270.92" incLanes=":B1_7_0 A1B1_0 A1B1_1" intLanes=":B1_1_0 :B1_1_1 :B1_3_0 :B1_9_0 :B1_9_1 :B1_11_0 :B1_12_0 :B1_13_0 :B1_13_1"/>
    <junction id=":B1_18_0" type="internal" x="270.92" y="261.39" incLanes=":B1_11_0 B2B1_0 B2B1_1" intLanes=":B1_0_0 :B1_1_0 :B1_1_1 :B1_5_0 :B1_5_1 :B1_7_0 :B1_13_0 :B1_13_1 :B1_15_0"/>
    <junction id=":B1_19_0" type="internal" x="261.39" y="269.08" incLanes=":B1_15_0 C1B1_0 C1B1_1" intLanes=":B1_1_0 :B1_1_1 :B1_3_0 :B1_4_0 :B1_5_0 :B1_5_1 :B1_9_0 :B1_9_1 :B1_11_0"/>
    <junction id=":B2_16_0" type="internal" x="269.08" y="428.61" incLanes=":B2_3_0 B1B2_0 B1B2_1" intLanes=":B2_5_0 :B2_5_1 :B2_7_0 :B2_8_0 :B2_9_0 :B2_9_1 :B2_13_0 :B2_13_1 :B2_15_0"/>
    <junction id=":B2_17_0" type="internal" x="278.61" y="420.92" incLanes=":B2_7_0 A2B2_0 A2B2_1" intLanes=":B2_1_0 :B2_1_1 :B2_3_0 :B2_9_0 :B2_9_1 :B2_11_0 :B2_12_0 :B2_13_0 :B2_13_1"/>
    <junction id=":B2_18_0" type="internal" x="270.92" y="411.39" incLanes=":B2_11_0 top1B2_0 top1B2_1" intLanes=":B2_0_0 :B2_1_0 :B2_1_1 :B2_5_0 :B2_5_1 :B2_7_0 :B2_13_0 :B2_13_1 :B2_15_0"/>
    <junction id=":B2_19_0" type="internal" x="261.39" y="419.08" incLanes=":B2_15_0 C2B2_0 C2B2_1" intLanes=":B2_1_0 :B2_1_1 :B2_3_0 :B2_4_0 :B2_5_0 :B2_5_1 :B2_9_0 :B2_9_1 :B2_11_0"/>
    <junction id=":C0_16_0" type="internal" x="419.08" y="128.61" incLanes=":C0_3_0 bottom2C0_0 bottom2C0_1" intLanes=":C0_5_0 :C0_5_1 :C0_7_0 :C0_8_0 :C0_9_0 :C0_9_1 :C0_13_0 :C0_13_1 :C0_15_0"/>
    <junction id=":C0_17_0" type="internal" x="428.61" y="120.92" incLanes=":C0_7_0 B0C0_0 B0C0_1" intLanes=":C0_1_0 :C0_1_1 :C0_3_0 :C0_9_0 :C0_9_1 :C0_11_0 :C0_12_0 :C0_13_0 :C0_13_1"/>
    <junction id=":C0_18_0" type="internal" x="420.92" y="111.39" incLanes=":C0_11_0 C1C0_0 C1C0_1" intLanes=":C0_0_0 :C0_1_0 :C0_1_1 :C0_5_0 :C0_5_1 :C0_7_0 :C0_13_0 :C0_13_1 :C0_15_0"/>
    <junction id=":C0_19_0" type="internal" x="411.39" y="119.08" incLanes=":C0_15_0 right0C0_0 right0C0_1" intLanes=":C0_1_0 :C0_1_1 :C0_3_0 :C0_4_0 :C0_5_0 :C0_5_1 :C0_9_0 :C0_9_1 :C0_11_0"/>
    <junction id=":C1_16_0" type="internal" x="419.08" y="278.61" incLanes=":C1_3_0 C0C1_0 C0C1_1" intLanes=":C1_5_0 :C1_5_1 :C1_7_0 :C1_8_0 :C1_9_0 :C1_9_1 :C1_13_0 :C1_13_1 :C1_15_0"/>
    <junction id=":C1_17_0" type="internal" x="428.61" y="270.92" incLanes=":C1_7_0 B1C1_0 B1C1_1" intLanes=":C1_1_0 :C1_1_1 :C1_3_0 :C1_9_0 :C1_9_1 :C1_11_0 :C1_12_0 :C1_13_0 :C1_13_1"/>
    <junction id=":C1_18_0" type="internal" x="420.92" y="261.39" incLanes=":C1_11_0 C2C1_0 C2C1_1" intLanes=":C1_0_0 :C1_1_0 :C1_1_1 :C1_5_0 :C1_5_1 :C1_7_0 :C1_13_0 :C1_13_1 :C1_15_0"/>
    <junction id=":C1_19_0" type="internal" x="411.39" y="269.08" incLanes=":C1_15_0 right1C1_0 right1C1_1" intLanes=":C1_1_0 :C1_1_1 :C1_3_0 :C1_4_0 :C1_5_0 :C1_5_1 :C1_9_0 :C1_9_1 :C1_11_0"/>
    <junction id=":C2_16_0" type="internal" x="419.08" y="428.61" incLanes=":C2_3_0 C1C2_0 C1C2_1" intLanes=":C2_5_0 :C2_5_1 :C2_7_0 :C2_8_0 :C2_9_0 :C2_9_1 :C2_13_0 :C2_13_1 :C2_15_0"/>
    <junction id=":C2_17_0" type="internal" x="428.61" y="420.92" incLanes=":C2_7_0 B2C2_0 B2C2_1" intLanes=":C2_1_0 :C2_1_1 :C2_3_0 :C2_9_0 :C2_9_1 :C2_11_0 :C2_12_0 :C2_13_0 :C2_13_1"/>
    <junction id=":C2_18_0" type="internal" x="420.92" y="411.39" incLanes=":C2_11_0 top2C2_0 top2C2_1" intLanes=":C2_0_0 :C2_1_0 :C2_1_1 :C2_5_0 :C2_5_1 :C2_7_0 :C2_13_0 :C2_13_1 :C2_15_0"/>
    <junction id=":C2_19_0" type="internal" x="411.39" y="419.08" incLanes=":C2_15_0 right2C2_0 right2C2_1" intLanes=":C2_1_0 :C2_1_1 :C2_3_0 :C2_4_0 :C2_5_0 :C2_5_1 :C2_9_0 :C2_9_1 :C2_11_0"/>

    <connection from="A0A1" to="A1B1" fromLane="0" toLane="0" via=":A1_8_0" tl="A1" linkIndex="8" dir="r" state="O"/>
    <connection from="A0A1" to="A1A2" fromLane="0" toLane="0" via=":A1_9_0" tl="A1" linkIndex="9" dir="s" state="O"/>
    <connection from="A0A1" to="A1A2" fromLane="1" toLane="1" via=":A1_9_1" tl="A1" linkIndex="10" dir="s" state="O"/>
    <connection from="A0A1" to="A1left1" fromLane="1" toLane="1" via=":A1_11_0" tl="A1" linkIndex="11" dir="l" state="o"/>
    <connection from="A0B0" to="B0bottom1" fromLane="0" toLane="0" via=":B0_12_0" tl="B0" linkIndex="12" dir="r" state="o"/>
    <connection from="A0B0" to="B0C0" fromLane="0" toLane="0" via=":B0_13_0" tl="B0" linkIndex="13" dir="s" state="o"/>
    <connection from="A0B0" to="B0C0" fromLane="1" toLane="1" via=":B0_13_1" tl="B0" linkIndex="14" dir="s" state="o"/>
    <connection from="A0B0" to="B0B1" fromLane="1" toLane="1" via=":B0_15_0" tl="B0" linkIndex="15" dir="l" state="o"/>
    <connection from="A1A0" to="A0left0" fromLane="0" toLane="0" via=":A0_0_0" tl="A0" linkIndex="0" dir="r" state="O"/>
    <connection from="A1A0" to="A0bottom0" fromLane="0" toLane="0" via=":A0_1_0" tl="A0" linkIndex="1" dir="s" state="O"/>
    <connection from="A1A0" to="A0bottom0" fromLane="1" toLane="1" via=":A0_1_1" tl="A0" linkIndex="2" dir="s" state="O"/>
    <connection from="A1A0" to="A0B0" fromLane="1" toLane="1" via=":A0_3_0" tl="A0" linkIndex="3" dir="l" state="o"/>
    <connection from="A1A2" to="A2B2" fromLane="0" toLane="0" via=":A2_8_0" tl="A2" linkIndex="8" dir="r" state="O"/>
    <connection from="A1A2" to="A2top0" fromLane="0" toLane="0" via=":A2_9_0" tl="A2" linkIndex="9" dir="s" state="O"/>
    <connection from="A1A2" to="A2top0" fromLane="1" toLane="1" via=":A2_9_1" tl="A2" linkIndex="10" dir="s" state="O"/>
    <connection from="A1A2" to="A2left2" fromLane="1" toLane="1" via=":A2_11_0" tl="A2" linkIndex="11" dir="l" state="o"/>
    <connection from="A1B1" to="B1B0" fromLane="0" toLane="0" via=":B1_12_0" tl="B1" linkIndex="12" dir="r" state="o"/>
    <connection from="A1B1" to="B1C1" fromLane="0" toLane="0" via=":B1_13_0" tl="B1" linkIndex="13" dir="s" state="o"/>
    <connection from="A1B1" to="B1C1" fromLane="1" toLane="1" via=":B1_13_1" tl="B1" linkIndex="14" dir="s" state="o"/>
    <connection from="A1B1" to="B1B2" fromLane="1" toLane="1" via=":B1_15_0" tl="B1" linkIndex="15" dir="l" state="o"/>
    <connection from="A2A1" to="A1left1" fromLane="0" toLane="0" via=":A1_0_0" tl="A1" linkIndex="0" dir="r" state="O"/>
    <connection from="A2A1" to="A1A0" fromLane="0" toLane="0" via=":A1_1_0" tl="A1" linkIndex="1" dir="s" state="O"/>
    <connection from="A2A1" to="A1A0" fromLane="1" toLane="1" via=":A1_1_1" tl="A1" linkIndex="2" dir="s" state="O"/>
    <connection from="A2A1" to="A1B1" fromLane="1" toLane="1" via=":A1_3_0" tl="A1" linkIndex="3" dir="l" state="o"/>
    <connection from="A2B2" to="B2B1" fromLane="0" toLane="0" via=":B2_12_0" tl="B2" linkIndex="12" dir="r" state="o"/>
    <connection from="A2B2" to="B2C2" fromLane="0" toLane="0" via=":B2_13_0" tl="B2" linkIndex="13" dir="s" state="o"/>
    <connection from="A2B2" to="B2C2" fromLane="1" toLane="1" via=":B2_13_1" tl="B2" linkIndex="14" dir="s" state="o"/>
    <connection from="A2B2" to="B2top1" fromLane="1" toLane="1" via=":B2_15_0" tl="B2" linkIndex="15" dir="l" state="o"/>
    <connection from="B0A0" to="A0A1" fromLane="0" toLane="0" via=":A0_4_0" tl="A0" linkIndex="4" dir="r" state="o"/>
    <connection from="B0A0" to="A0left0" fromLane="0" toLane="0" via=":A0_5_0" tl="A0" linkIndex="5" dir="s" state="o"/>
    <connection from="B0A0" to="A0left0" fromLane="1" toLane="1" via=":A0_5_1" tl="A0" linkIndex="6" dir="s" state="o"/>
    <connection from="B0A0" to="A0bottom0" fromLane="1" toLane="1" via=":A0_7_0" tl="A0" linkIndex="7" dir="l" state="o"/>
    <connection from="B0B1" to="B1C1" fromLane="0" toLane="0" via=":B1_8_0" tl="B1" linkIndex="8" dir="r" state="O"/>
    <connection from="B0B1" to="B1B2" fromLane="0" toLane="0" via=":B1_9_0" tl="B1" linkIndex="9" dir="s" state="O"/>
    <connection from="B0B1" to="B1B2" fromLane="1" toLane="1" via=":B1_9_1" tl="B1" linkIndex="10" dir="s" state="O"/>
    <connection from="B0B1" to="B1A1" fromLane="1" toLane="1" via=":B1_11_0" tl="B1" linkIndex="11" dir="l" state="o"/>
    <connection from="B0C0" to="C0bottom2" fromLane="0" toLane="0" via=":C0_12_0" tl="C0" linkIndex="12" dir="r" state="o"/>
    <connection from="B0C0" to="C0right0" fromLane="0" toLane="0" via=":C0_13_0" tl="C0" linkIndex="13" dir="s" state="o"/>
    <connection from="B0C0" to="C0right0" fromLane="1" toLane="1" via=":C0_13_1" tl="C0" linkIndex="14" dir="s" state="o"/>
    <connection from="B0C0" to="C0C1" fromLane="1" toLane="1" via=":C0_15_0" tl="C0" linkIndex="15" dir="l" state="o"/>
    <connection from="B1A1" to="A1A2" fromLane="0" toLane="0" via=":A1_4_0" tl="A1" linkIndex="4" dir="r" state="o"/>
    <connection from="B1A1" to="A1left1" fromLane="0" toLane="0" via=":A1_5_0" tl="A1" linkIndex="5" dir="s" state="o"/>
    <connection from="B1A1" to="A1left1" fromLane="1" toLane="1" via=":A1_5_1" tl="A1" linkIndex="6" dir="s" state="o"/>
    <connection from="B1A1" to="A1A0" fromLane="1" toLane="1" via=":A1_7_0" tl="A1" linkIndex="7" dir="l" state="o"/>
    <connection from="B1B0" to="B0A0" fromLane="0" toLane="0" via=":B0_0_0" tl="B0" linkIndex="0" dir="r" state="O"/>
    <connection from="B1B0" to="B0bottom1" fromLane="0" toLane="0" via=":B0_1_0" tl="B0" linkIndex="1" dir="s" state="O"/>
    <connection from="B1B0" to="B0bottom1" fromLane="1" toLane="1" via=":B0_1_1" tl="B0" linkIndex="2" dir="s" state="O"/>
    <connection from="B1B0" to="B0C0" fromLane="1" toLane="1" via=":B0_3_0" tl="B0" linkIndex="3" dir="l" state="o"/>
    <connection from="B1B2" to="B2C2" fromLane="0" toLane="0" via=":B2_8_0" tl="B2" linkIndex="8" dir="r" state="O"/>
    <connection from="B1B2" to="B2top1" fromLane="0" toLane="0" via=":B2_9_0" tl="B2" linkIndex="9" dir="s" state="O"/>
    <connection from="B1B2" to="B2top1" fromLane="1" toLane="1" via=":B2_9_1" tl="B2" linkIndex="10" dir="s" state="O"/>
    <connection from="B1B2" to="B2A2" fromLane="1" toLane="1" via=":B2_11_0" tl="B2" linkIndex="11" dir="l" state="o"/>
    <connection from="B1C1" to="C1C0" fromLane="0" toLane="0" via=":C1_12_0" tl="C1" linkIndex="12" dir="r" state="o"/>
    <connection from="B1C1" to="C1right1" fromLane="0" toLane="0" via=":C1_13_0" tl="C1" linkIndex="13" dir="s" state="o"/>
    <connection from="B1C1" to="C1right1" fromLane="1" toLane="1" via=":C1_13_1" tl="C1" linkIndex="14" dir="s" state="o"/>
    <connection from="B1C1" to="C1C2" fromLane="1" toLane="1" via=":C1_15_0" tl="C1" linkIndex="15" dir="l" state="o"/>
    <connection from="B2A2" to="A2top0" fromLane="0" toLane="0" via=":A2_4_0" tl="A2" linkIndex="4" dir="r" state="o"/>
    <connection from="B2A2" to="A2left2" fromLane="0" toLane="0" via=":A2_5_0" tl="A2" linkIndex="5" dir="s" state="o"/>
    <connection from="B2A2" to="A2left2" fromLane="1" toLane="1" via=":A2_5_1" tl="A2" linkIndex="6" dir="s" state="o"/>
    <connection from="B2A2" to="A2A1" fromLane="1" toLane="1" via=":A2_7_0" tl="A2" linkIndex="7" dir="l" state="o"/>
    <connection from="B2B1" to="B1A1" fromLane="0" toLane="0" via=":B1_0_0" tl="B1" linkIndex="0" dir="r" state="O"/>
    <connection from="B2B1" to="B1B0" fromLane="0" toLane="0" via=":B1_1_0" tl="B1" linkIndex="1" dir="s" state="O"/>
    <connection from="B2B1" to="B1B0" fromLane="1" toLane="1" via=":B1_1_1" tl="B1" linkIndex="2" dir="s" state="O"/>
    <connection from="B2B1" to="B1C1" fromLane="1" toLane="1" via=":B1_3_0" tl="B1" linkIndex="3" dir="l" state="o"/>
    <connection from="B2C2" to="C2C1" fromLane="0" toLane="0" via=":C2_12_0" tl="C2" linkIndex="12" dir="r" state="o"/>
    <connection from="B2C2" to="C2right2" fromLane="0" toLane="0" via=":C2_13_0" tl="C2" linkIndex="13" dir="s" state="o"/>
    <connection from="B2C2" to="C2right2" fromLane="1" toLane="1" via=":C2_13_1" tl="C2" linkIndex="14" dir="s" state="o"/>
    <connection from="B2C2" to="C2top2" fromLane="1" toLane="1" via=":C2_15_0" tl="C2" linkIndex="15" dir="l" state="o"/>
    <connection from="C0B0" to="B0B1" fromLane="0" toLane="0" via=":B0_4_0" tl="B0" linkIndex="4" dir="r" state="o"/>
    <connection from="C0B0" to="B0A0" fromLane="0" toLane="0" via=":B0_5_0" tl="B0" linkIndex="5" dir="s" state="o"/>
    <connection from="C0B0" to="B0A0" fromLane="1" toLane="1" via=":B0_5_1" tl="B0" linkIndex="6" dir="s" state="o"/>
    <connection from="C0B0" to="B0bottom1" fromLane="1" toLane="1" via=":B0_7_0" tl="B0" linkIndex="7" dir="l" state="o"/>
    <connection from="C0C1" to="C1right1" fromLane="0" toLane="0" via=":C1_8_0" tl="C1" linkIndex="8" dir="r" state="O"/>
    <connection from="C0C1" to="C1C2" fromLane="0" toLane="0" via=":C1_9_0" tl="C1" linkIndex="9" dir="s" state="O"/>
    <connection from="C0C1" to="C1C2" fromLane="1" toLane="1" via=":C1_9_1" tl="C1" linkIndex="10" dir="s" state="O"/>
    <connection from="C0C1" to="C1B1" fromLane="1" toLane="1" via=":C1_11_0" tl="C1" linkIndex="11" dir="l" state="o"/>
    <connection from="C1B1" to="B1B2" fromLane="0" toLane="0" via=":B1_4_0" tl="B1" linkIndex="4" dir="r" state="o"/>
    <connection from="C1B1" to="B1A1" fromLane="0" toLane="0" via=":B1_5_0" tl="B1" linkIndex="5" dir="s" state="o"/>
    <connection from="C1B1" to="B1A1" fromLane="1" toLane="1" via=":B1_5_1" tl="B1" linkIndex="6" dir="s" state="o"/>
    <connection from="C1B1" to="B1B0" fromLane="1" toLane="1" via=":B1_7_0" tl="B1" linkIndex="7" dir="l" state="o"/>
    <connection from="C1C0" to="C0B0" fromLane="0" toLane="0" via=":C0_0_0" tl="C0" linkIndex="0" dir="r" state="O"/>
    <connection from="C1C0" to="C0bottom2" fromLane="0" toLane="0" via=":C0_1_0" tl="C0" linkIndex="1" dir="s" state="O"/>
    <connection from="C1C0" to="C0bottom2" fromLane="1" toLane="1" via=":C0_1_1" tl="C0" linkIndex="2" dir="s" state="O"/>
    <connection from="C1C0" to="C0right0" fromLane="1" toLane="1" via=":C0_3_0" tl="C0" linkIndex="3" dir="l" state="o"/>
    <connection from="C1C2" to="C2right2" fromLane="0" toLane="0" via=":C2_8_0" tl="C2" linkIndex="8" dir="r" state="O"/>
    <connection from="C1C2" to="C2top2" fromLane="0" toLane="0" via=":C2_9_0" tl="C2" linkIndex="9" dir="s" state="O"/>
    <connection from="C1C2" to="C2top2" fromLane="1" toLane="1" via=":C2_9_1" tl="C2" linkIndex="10" dir="s" state="O"/>
    <connection from="C1C2" to="C2B2" fromLane="1" toLane="1" via=":C2_11_0" tl="C2" linkIndex="11" dir="l" state="o"/>
    <connection from="C2B2" to="B2top1" fromLane="0" toLane="0" via=":B2_4_0" tl="B2" linkIndex="4" dir="r" state="o"/>
    <connection from="C2B2" to="B2A2" fromLane="0" toLane="0" via=":B2_5_0" tl="B2" linkIndex="5" dir="s" state="o"/>
    <connection from="C2B2" to="B2A2" fromLane="1" toLane="1" via=":B2_5_1" tl="B2" linkIndex="6" dir="s" state="o"/>
    <connection from="C2B2" to="B2B1" fromLane="1" toLane="1" via=":B2_7_0" tl="B2" linkIndex="7" dir="l" state="o"/>
    <connection from="C2C1" to="C1B1" fromLane="0" toLane="0" via=":C1_0_0" tl="C1" linkIndex="0" dir="r" state="O"/>
    <connection from="C2C1" to="C1C0" fromLane="0" toLane="0" via=":C1_1_0" tl="C1" linkIndex="1" dir="s" state="O"/>
    <connection from="C2C1" to="C1C0" fromLane="1" toLane="1" via=":C1_1_1" tl="C1" linkIndex="2" dir="s" state="O"/>
    <connection from="C2C1" to="C1right1" fromLane="1" toLane="1" via=":C1_3_0" tl="C1" linkIndex="3" dir="l" state="o"/>
    <connection from="bottom0A0" to="A0B0" fromLane="0" toLane="0" via=":A0_8_0" tl="A0" linkIndex="8" dir="r" state="O"/>
    <connection from="bottom0A0" to="A0A1" fromLane="0" toLane="0" via=":A0_9_0" tl="A0" linkIndex="9" dir="s" state="O"/>
    <connection from="bottom0A0" to="A0A1" fromLane="1" toLane="1" via=":A0_9_1" tl="A0" linkIndex="10" dir="s" state="O"/>
    <connection from="bottom0A0" to="A0left0" fromLane="1" toLane="1" via=":A0_11_0" tl="A0" linkIndex="11" dir="l" state="o"/>
    <connection from="bottom1B0" to="B0C0" fromLane="0" toLane="0" via=":B0_8_0" tl="B0" linkIndex="8" dir="r" state="O"/>
    <connection from="bottom1B0" to="B0B1" fromLane="0" toLane="0" via=":B0_9_0" tl="B0" linkIndex="9" dir="s" state="O"/>
    <connection from="bottom1B0" to="B0B1" fromLane="1" toLane="1" via=":B0_9_1" tl="B0" linkIndex="10" dir="s" state="O"/>
    <connection from="bottom1B0" to="B0A0" fromLane="1" toLane="1" via=":B0_11_0" tl="B0" linkIndex="11" dir="l" state="o"/>
    <connection from="bottom2C0" to="C0right0" fromLane="0" toLane="0" via=":C0_8_0" tl="C0" linkIndex="8" dir="r" state="O"/>
    <connection from="bottom2C0" to="C0C1" fromLane="0" toLane="0" via=":C0_9_0" tl="C0" linkIndex="9" dir="s" state="O"/>
    <connection from="bottom2C0" to="C0C1" fromLane="1" toLane="1" via=":C0_9_1" tl="C0" linkIndex="10" dir="s" state="O"/>
    <connection from="bottom2C0" to="C0B0" fromLane="1" toLane="1" via=":C0_11_0" tl="C0" linkIndex="11" dir="l" state="o"/>
    <connection from="left0A0" to="A0bottom0" fromLane="0" toLane="0" via=":A0_12_0" tl="A0" linkIndex="12" dir="r" state="o"/>
    <connection from="left0A0" to="A0B0" fromLane="0" toLane="0" via=":A0_13_0" tl="A0" linkIndex="13" dir="s" state="o"/>
    <connection from="left0A0" to="A0B0" fromLane="1" toLane="1" via=":A0_13_1" tl="A0" linkIndex="14" dir="s" state="o"/>
    <connection from="left0A0" to="A0A1" fromLane="1" toLane="1" via=":A0_15_0" tl="A0" linkIndex="15" dir="l" state="o"/>
    <connection from="left1A1" to="A1A0" fromLane="0" toLane="0" via=":A1_12_0" tl="A1" linkIndex="12" dir="r" state="o"/>
    <connection from="left1A1" to="A1B1" fromLane="0" toLane="0" via=":A1_13_0" tl="A1" linkIndex="13" dir="s" state="o"/>
    <connection from="left1A1" to="A1B1" fromLane="1" toLane="1" via=":A1_13_1" tl="A1" linkIndex="14" dir="s" state="o"/>
    <connection from="left1A1" to="A1A2" fromLane="1" toLane="1" via=":A1_15_0" tl="A1" linkIndex="15" dir="l" state="o"/>
    <connection from="left2A2" to="A2A1" fromLane="0" toLane="0" via=":A2_12_0" tl="A2" linkIndex="12" dir="r" state="o"/>
    <connection from="left2A2" to="A2B2" fromLane="0" toLane="0" via=":A2_13_0" tl="A2" linkIndex="13" dir="s" state="o"/>
    <connection from="left2A2" to="A2B2" fromLane="1" toLane="1" via=":A2_13_1" tl="A2" linkIndex="14" dir="s" state="o"/>
    <connection from="left2A2" to="A2top0" fromLane="1" toLane="1" via=":A2_15_0" tl="A2" linkIndex="15" dir="l" state="o"/>
    <connection from="right0C0" to="C0C1" fromLane="0" toLane="0" via=":C0_4_0" tl="C0" linkIndex="4" dir="r" state="o"/>
    <connection from="right0C0" to="C0B0" fromLane="0" toLane="0" via=":C0_5_0" tl="C0" linkIndex="5" dir="s" state="o"/>
    <connection from="right0C0" to="C0B0" fromLane="1" toLane="1" via=":C0_5_1" tl="C0" linkIndex="6" dir="s" state="o"/>
    <connection from="right0C0" to="C0bottom2" fromLane="1" toLane="1" via=":C0_7_0" tl="C0" linkIndex="7" dir="l" state="o"/>
    <connection from="right1C1" to="C1C2" fromLane="0" toLane="0" via=":C1_4_0" tl="C1" linkIndex="4" dir="r" state="o"/>
    <connection from="right1C1" to="C1B1" fromLane="0" toLane="0" via=":C1_5_0" tl="C1" linkIndex="5" dir="s" state="o"/>
    <connection from="right1C1" to="C1B1" fromLane="1" toLane="1" via=":C1_5_1" tl="C1" linkIndex="6" dir="s" state="o"/>
    <connection from="right1C1" to="C1C0" fromLane="1" toLane="1" via=":C1_7_0" tl="C1" linkIndex="7" dir="l" state="o"/>
    <connection from="right2C2" to="C2top2" fromLane="0" toLane="0" via=":C2_4_0" tl="C2" linkIndex="4" dir="r" state="o"/>
    <connection from="right2C2" to="C2B2" fromLane="0" toLane="0" via=":C2_5_0" tl="C2" linkIndex="5" dir="s" state="o"/>
    <connection from="right2C2" to="C2B2" fromLane="1" toLane="1" via=":C2_5_1" tl="C2" linkIndex="6" dir="s" state="o"/>
    <connection from="right2C2" to="C2C1" fromLane="1" toLane="1" via=":C2_7_0" tl="C2" linkIndex="7" dir="l" state="o"/>
    <connection from="top0A2" to="A2left2" fromLane="0" toLane="0" via=":A2_0_0" tl="A2" linkIndex="0" dir="r" state="O"/>
    <connection from="top0A2" to="A2A1" fromLane="0" toLane="0" via=":A2_1_0" tl="A2" linkIndex="1" dir="s" state="O"/>
    <connection from="top0A2" to="A2A1" fromLane="1" toLane="1" via=":A2_1_1" tl="A2" linkIndex="2" dir="s" state="O"/>
    <connection from="top0A2" to="A2B2" fromLane="1" toLane="1" via=":A2_3_0" tl="A2" linkIndex="3" dir="l" state="o"/>
    <connection from="top1B2" to="B2A2" fromLane="0" toLane="0" via=":B2_0_0" tl="B2" linkIndex="0" dir="r" state="O"/>
    <connection from="top1B2" to="B2B1" fromLane="0" toLane="0" via=":B2_1_0" tl="B2" linkIndex="1" dir="s" state="O"/>
    <connection from="top1B2" to="B2B1" fromLane="1" toLane="1" via=":B2_1_1" tl="B2" linkIndex="2" dir="s" state="O"/>
    <connection from="top1B2" to="B2C2" fromLane="1" toLane="1" via=":B2_3_0" tl="B2" linkIndex="3" dir="l" state="o"/>
    <connection from="top2C2" to="C2B2" fromLane="0" toLane="0" via=":C2_0_0" tl="C2" linkIndex="0" dir="r" state="O"/>
    <connection from="top2C2" to="C2C1" fromLane="0" toLane="0" via=":C2_1_0" tl="C2" linkIndex="1" dir="s" state="O"/>
    <connection from="top2C2" to="C2C1" fromLane="1" toLane="1" via=":C2_1_1" tl="C2" linkIndex="2" dir="s" state="O"/>
    <connection from="top2C2" to="C2right2" fromLane="1" toLane="1" via=":C2_3_0" tl="C2" linkIndex="3" dir="l" state="o"/>

    <connection from=":A0_0" to="A0left0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A0_1" to="A0bottom0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A0_1" to="A0bottom0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A0_3" to="A0B0" fromLane="0" toLane="1" via=":A0_16_0" dir="l" state="m"/>
    <connection from=":A0_16" to="A0B0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A0_4" to="A0A1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A0_5" to="A0left0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A0_5" to="A0left0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A0_7" to="A0bottom0" fromLane="0" toLane="1" via=":A0_17_0" dir="l" state="m"/>
    <connection from=":A0_17" to="A0bottom0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A0_8" to="A0B0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A0_9" to="A0A1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A0_9" to="A0A1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A0_11" to="A0left0" fromLane="0" toLane="1" via=":A0_18_0" dir="l" state="m"/>
    <connection from=":A0_18" to="A0left0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A0_12" to="A0bottom0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A0_13" to="A0B0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A0_13" to="A0B0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A0_15" to="A0A1" fromLane="0" toLane="1" via=":A0_19_0" dir="l" state="m"/>
    <connection from=":A0_19" to="A0A1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A1_0" to="A1left1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A1_1" to="A1A0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A1_1" to="A1A0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A1_3" to="A1B1" fromLane="0" toLane="1" via=":A1_16_0" dir="l" state="m"/>
    <connection from=":A1_16" to="A1B1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A1_4" to="A1A2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A1_5" to="A1left1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A1_5" to="A1left1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A1_7" to="A1A0" fromLane="0" toLane="1" via=":A1_17_0" dir="l" state="m"/>
    <connection from=":A1_17" to="A1A0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A1_8" to="A1B1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A1_9" to="A1A2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A1_9" to="A1A2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A1_11" to="A1left1" fromLane="0" toLane="1" via=":A1_18_0" dir="l" state="m"/>
    <connection from=":A1_18" to="A1left1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A1_12" to="A1A0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A1_13" to="A1B1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A1_13" to="A1B1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A1_15" to="A1A2" fromLane="0" toLane="1" via=":A1_19_0" dir="l" state="m"/>
    <connection from=":A1_19" to="A1A2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A2_0" to="A2left2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A2_1" to="A2A1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A2_1" to="A2A1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A2_3" to="A2B2" fromLane="0" toLane="1" via=":A2_16_0" dir="l" state="m"/>
    <connection from=":A2_16" to="A2B2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A2_4" to="A2top0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A2_5" to="A2left2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A2_5" to="A2left2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A2_7" to="A2A1" fromLane="0" toLane="1" via=":A2_17_0" dir="l" state="m"/>
    <connection from=":A2_17" to="A2A1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A2_8" to="A2B2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A2_9" to="A2top0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A2_9" to="A2top0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A2_11" to="A2left2" fromLane="0" toLane="1" via=":A2_18_0" dir="l" state="m"/>
    <connection from=":A2_18" to="A2left2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":A2_12" to="A2A1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A2_13" to="A2B2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A2_13" to="A2B2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":A2_15" to="A2top0" fromLane="0" toLane="1" via=":A2_19_0" dir="l" state="m"/>
    <connection from=":A2_19" to="A2top0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B0_0" to="B0A0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B0_1" to="B0bottom1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B0_1" to="B0bottom1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B0_3" to="B0C0" fromLane="0" toLane="1" via=":B0_16_0" dir="l" state="m"/>
    <connection from=":B0_16" to="B0C0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B0_4" to="B0B1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B0_5" to="B0A0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B0_5" to="B0A0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B0_7" to="B0bottom1" fromLane="0" toLane="1" via=":B0_17_0" dir="l" state="m"/>
    <connection from=":B0_17" to="B0bottom1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B0_8" to="B0C0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B0_9" to="B0B1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B0_9" to="B0B1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B0_11" to="B0A0" fromLane="0" toLane="1" via=":B0_18_0" dir="l" state="m"/>
    <connection from=":B0_18" to="B0A0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B0_12" to="B0bottom1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B0_13" to="B0C0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B0_13" to="B0C0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B0_15" to="B0B1" fromLane="0" toLane="1" via=":B0_19_0" dir="l" state="m"/>
    <connection from=":B0_19" to="B0B1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B1_0" to="B1A1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B1_1" to="B1B0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B1_1" to="B1B0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B1_3" to="B1C1" fromLane="0" toLane="1" via=":B1_16_0" dir="l" state="m"/>
    <connection from=":B1_16" to="B1C1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B1_4" to="B1B2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B1_5" to="B1A1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B1_5" to="B1A1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B1_7" to="B1B0" fromLane="0" toLane="1" via=":B1_17_0" dir="l" state="m"/>
    <connection from=":B1_17" to="B1B0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B1_8" to="B1C1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B1_9" to="B1B2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B1_9" to="B1B2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B1_11" to="B1A1" fromLane="0" toLane="1" via=":B1_18_0" dir="l" state="m"/>
    <connection from=":B1_18" to="B1A1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B1_12" to="B1B0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B1_13" to="B1C1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B1_13" to="B1C1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B1_15" to="B1B2" fromLane="0" toLane="1" via=":B1_19_0" dir="l" state="m"/>
    <connection from=":B1_19" to="B1B2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B2_0" to="B2A2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B2_1" to="B2B1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B2_1" to="B2B1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B2_3" to="B2C2" fromLane="0" toLane="1" via=":B2_16_0" dir="l" state="m"/>
    <connection from=":B2_16" to="B2C2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B2_4" to="B2top1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B2_5" to="B2A2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B2_5" to="B2A2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B2_7" to="B2B1" fromLane="0" toLane="1" via=":B2_17_0" dir="l" state="m"/>
    <connection from=":B2_17" to="B2B1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B2_8" to="B2C2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B2_9" to="B2top1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B2_9" to="B2top1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B2_11" to="B2A2" fromLane="0" toLane="1" via=":B2_18_0" dir="l" state="m"/>
    <connection from=":B2_18" to="B2A2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":B2_12" to="B2B1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B2_13" to="B2C2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B2_13" to="B2C2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B2_15" to="B2top1" fromLane="0" toLane="1" via=":B2_19_0" dir="l" state="m"/>
    <connection from=":B2_19" to="B2top1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C0_0" to="C0B0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C0_1" to="C0bottom2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C0_1" to="C0bottom2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C0_3" to="C0right0" fromLane="0" toLane="1" via=":C0_16_0" dir="l" state="m"/>
    <connection from=":C0_16" to="C0right0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C0_4" to="C0C1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C0_5" to="C0B0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C0_5" to="C0B0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C0_7" to="C0bottom2" fromLane="0" toLane="1" via=":C0_17_0" dir="l" state="m"/>
    <connection from=":C0_17" to="C0bottom2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C0_8" to="C0right0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C0_9" to="C0C1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C0_9" to="C0C1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C0_11" to="C0B0" fromLane="0" toLane="1" via=":C0_18_0" dir="l" state="m"/>
    <connection from=":C0_18" to="C0B0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C0_12" to="C0bottom2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C0_13" to="C0right0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C0_13" to="C0right0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C0_15" to="C0C1" fromLane="0" toLane="1" via=":C0_19_0" dir="l" state="m"/>
    <connection from=":C0_19" to="C0C1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C1_0" to="C1B1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C1_1" to="C1C0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C1_1" to="C1C0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C1_3" to="C1right1" fromLane="0" toLane="1" via=":C1_16_0" dir="l" state="m"/>
    <connection from=":C1_16" to="C1right1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C1_4" to="C1C2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C1_5" to="C1B1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C1_5" to="C1B1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C1_7" to="C1C0" fromLane="0" toLane="1" via=":C1_17_0" dir="l" state="m"/>
    <connection from=":C1_17" to="C1C0" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C1_8" to="C1right1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C1_9" to="C1C2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C1_9" to="C1C2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C1_11" to="C1B1" fromLane="0" toLane="1" via=":C1_18_0" dir="l" state="m"/>
    <connection from=":C1_18" to="C1B1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C1_12" to="C1C0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C1_13" to="C1right1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C1_13" to="C1right1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C1_15" to="C1C2" fromLane="0" toLane="1" via=":C1_19_0" dir="l" state="m"/>
    <connection from=":C1_19" to="C1C2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C2_0" to="C2B2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C2_1" to="C2C1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C2_1" to="C2C1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C2_3" to="C2right2" fromLane="0" toLane="1" via=":C2_16_0" dir="l" state="m"/>
    <connection from=":C2_16" to="C2right2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C2_4" to="C2top2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C2_5" to="C2B2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C2_5" to="C2B2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C2_7" to="C2C1" fromLane="0" toLane="1" via=":C2_17_0" dir="l" state="m"/>
    <connection from=":C2_17" to="C2C1" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C2_8" to="C2right2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C2_9" to="C2top2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C2_9" to="C2top2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C2_11" to="C2B2" fromLane="0" toLane="1" via=":C2_18_0" dir="l" state="m"/>
    <connection from=":C2_18" to="C2B2" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C2_12" to="C2C1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C2_13" to="C2right2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C2_13" to="C2right2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C2_15" to="C2top2" fromLane="0" toLane="1" via=":C2_19_0" dir="l" state="m"/>
    <connection from=":C2_19" to="C2top2" fromLane="0" toLane="1" dir="l" state="M"/>

</net>
