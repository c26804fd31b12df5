// The paper's 10 x 10 x 5 cm block (built-in kernel), graded for the 2 cm sphere pressed into the
// top centre: cells of lf within r0 of the point (0.05, 0.05, 0.05), growing linearly with the
// distance to lc at r1, lc beyond. Included by the block_*.geo files, which set lf, r0 and r1.
// r0 = 12 mm covers the contact radius sqrt(R d) = 10 mm at 5 mm depth; the sizes come from the
// field alone (not from the points, the boundary or the curvature).
lc = 0.01;
Point(1) = {0, 0, 0, lc};
Point(2) = {0.1, 0, 0, lc};
Point(3) = {0.1, 0.1, 0, lc};
Point(4) = {0, 0.1, 0, lc};
Point(5) = {0, 0, 0.05, lc};
Point(6) = {0.1, 0, 0.05, lc};
Point(7) = {0.1, 0.1, 0.05, lc};
Point(8) = {0, 0.1, 0.05, lc};
Point(9) = {0.05, 0.05, 0.05, lf};  // the centre of the top face, embedded in it
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Line(5) = {5, 6};
Line(6) = {6, 7};
Line(7) = {7, 8};
Line(8) = {8, 5};
Line(9) = {1, 5};
Line(10) = {2, 6};
Line(11) = {3, 7};
Line(12) = {4, 8};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {5, 6, 7, 8};
Curve Loop(3) = {1, 10, -5, -9};
Curve Loop(4) = {2, 11, -6, -10};
Curve Loop(5) = {3, 12, -7, -11};
Curve Loop(6) = {4, 9, -8, -12};
Plane Surface(1) = {1};
Plane Surface(2) = {2};
Plane Surface(3) = {3};
Plane Surface(4) = {4};
Plane Surface(5) = {5};
Plane Surface(6) = {6};
Point{9} In Surface{2};
Surface Loop(1) = {1, 2, 3, 4, 5, 6};
Volume(1) = {1};
Physical Volume("block", 1) = {1};
Physical Surface("bottom", 2) = {1};
Physical Surface("top", 3) = {2};

Field[1] = Distance;
Field[1].PointsList = {9};
Field[2] = Threshold;
Field[2].InField = 1;
Field[2].SizeMin = lf;
Field[2].SizeMax = lc;
Field[2].DistMin = r0;
Field[2].DistMax = r1;
Background Field = 2;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromCurvature = 0;
