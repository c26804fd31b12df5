// Graded block: 1.25 mm cells under the sphere (within 12 mm of the top centre), 1 cm from 45 mm.
lf = 0.00125;
r0 = 0.012;
r1 = 0.045;
Include "block.geo";
