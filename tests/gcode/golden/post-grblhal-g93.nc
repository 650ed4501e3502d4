(Program: synthetic)
(Fresa G-code for grblHAL, mm and degrees)
(Setup: setup 1 of 2: A = 0 deg, side region 1)
(Tool: T1 flat 3 mm 2-flute, D3 mm)
(Tool: T2 ball 1 mm 2-flute, D1 mm)
(Stock: cylinder D70 x 120 mm, PVC)
(Zero: X at the left face, Y and Z on the rotary axis)
(Estimated time: 0 h 12 min 34 s = 754 s)
(Clamp the stock in the chuck with 10 mm engaged [check the tailstock].)
G21
G17 G90 G91.1 G94
(Roughing)
M5
(MSG, change to tool T1 flat 3 mm 2-flute, D3 mm, set its length, then resume)
T1 M0
S18000 M3
G4 P2
G0 X0 Y0 Z40 A0
G0 X10 Y-5
G0 Z2
G1 Z-1 F300
G1 X30 F1200
G1 Y5
G3 X20 Y15 I-10 J0 F900
G3 X10 Y5 I0 J-10
G0 Z40
(Index A to 90 deg)
G0 A90
M5
(MSG, change to tool T2 ball 1 mm 2-flute, D1 mm, set its length, then resume)
T2 M0
S20000 M3
G0 X15 Y0
G0 Z2
G1 Z0.5 F200
(Rotary finishing in inverse time)
G93 G1 X16 A180 F20
G1 X17 A270 F20
G1 A300 F50
G94 G1 X20 F800
(MSG, Check the surface, then resume)
M0
M5
G0 Z40
M30
