; wireplan 0.1.0 G-code for a 5-axis wireframe print
; source: generated tetrahedron (tests/readers.rs)
; profile: default-5dof
; status: complete
; steps: 6 (unprinted edges: 0)
; machine = pivot + R_B(b)*R_C(c)*model, pivot [0.000, 0.000, 0.000] mm; head vertical; B = 1.000*b about machine Y, C = 1.000*c about the platform normal (continuous)
; wire 0.800 mm, filament 1.750 mm, relative E 0.20898 per mm of strand
; estimated time 0.6 min: strands 0.4, dwells 0.1, moves between strands 0.1 (4 starts, 31.3 mm lifted, 79.6 mm travelled, 281.6 deg turned)
G21 ; millimetres
G90 ; absolute positions
M83 ; relative extrusion
G28 ; home
M109 S210 ; heat the hotend and wait
; step 0: edge 0, vertex 0 -> 1, strip 0
G0 X0.000 Y0.000 Z2.000 F3000 ; travel
G0 Z0.000 F3000 ; approach
G1 X20.000 Y0.000 Z0.000 E4.180 F300
G4 P500 ; cool the node
; step 1: edge 3, vertex 1 -> 2, strip 0
G1 X10.000 Y17.321 Z0.000 E4.180 F300
G4 P500 ; cool the node
; step 2: edge 1, vertex 2 -> 0, strip 0
G1 X0.000 Y0.000 Z0.000 E4.180 F300
G4 P500 ; cool the node
; step 3: edge 2, vertex 0 -> 3, strip 1
G0 Z12.500 F3000 ; lift
G0 B-36.870 C-90.000 F3000 ; turn the platform
G0 X0.000 Y0.000 Z2.000 F3000 ; travel
G0 Z0.000 F3000 ; approach
G1 X-5.179 Y-10.000 Z16.528 E4.180 F300
G4 P500 ; cool the node
; step 4: edge 4, vertex 1 -> 3, strip 2
G0 Z20.500 F3000 ; lift
G0 B36.870 C-90.000 F3000 ; turn the platform
G0 X0.000 Y-20.000 Z2.000 F3000 ; travel
G0 Z0.000 F3000 ; approach
G1 X14.417 Y-10.000 Z9.600 E4.180 F300
G4 P500 ; cool the node
; step 5: edge 5, vertex 2 -> 3, strip 3
G0 Z11.600 F3000 ; lift
G0 X13.856 Y-10.000 Z20.500 F3000 ; travel
G0 B-36.870 C-90.000 F3000 ; turn the platform
G0 Z10.392 F3000 ; approach
G1 X-5.179 Y-10.000 Z16.528 E4.180 F300
G4 P500 ; cool the node
G0 Z20.500 F3000 ; lift
G0 B0.000 C-90.000 F3000 ; turn the platform
M104 S0 ; hotend off
M84 ; motors off
; end of wireplan G-code
