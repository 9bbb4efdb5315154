// A quarter of a thick ring a <= r <= b, plane strain, for cases/verification/lame_from_file.py.
// The sides are named by physical curves; the case's boundary conditions use those names.
a = 1.0;
b = 4.0;
h = 0.08;
Point(1) = {0, 0, 0, h};
Point(2) = {a, 0, 0, h};
Point(3) = {b, 0, 0, 4 * h};
Point(4) = {0, b, 0, 4 * h};
Point(5) = {0, a, 0, h};
Line(1) = {2, 3};
Circle(2) = {3, 1, 4};
Line(3) = {4, 5};
Circle(4) = {5, 1, 2};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("bottom") = {1};
Physical Curve("outer") = {2};
Physical Curve("left") = {3};
Physical Curve("inner") = {4};
Physical Surface("ring") = {1};
