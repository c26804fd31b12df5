// Graded block: 2.5 mm cells under the sphere (within 12 mm of the top centre), 1 cm from 40 mm.
lf = 0.0025;
r0 = 0.012;
r1 = 0.04;
Include "block.geo";
