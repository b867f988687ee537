%
O1001 (PAPER CASE - SHOULDER MILLING AL6082, D10 2 FLUTES, AP 2 MM, AE 5 MM)
(program frame: origin on the stock's top edge, x = stock min, y = 0; placed by the job's path.program_origin_mm)
(the tool centre runs on the y = 0 face: half immersion; the tip 2 mm below the top: ap = 2 mm)
N10 G21 G90 G17 G94
N20 T1 M6
N30 S11250 M3
N40 G0 X-15. Y0. Z5.        (approach above the entry point, 15 mm before the block in x)
N50 G0 Z-2.                 (rapid down in the air, outside the stock: dropped from the machining path)
N60 G1 X75. F2250.          (the 90 mm pass at 37.5 mm/s)
N70 G0 Z5.                  (retract, dropped)
N80 M5
N90 M30
%
