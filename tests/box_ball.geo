// A box [0, 2] x [0, 1]^2 with a ball of radius 0.3 inside, for the tests
// and benchmarks of tagged files (tests/stream_tags.cpp, bench/tags.sh):
// regions "ball" (7) and "shell" (8); boundaries "sphere" (21, between the
// regions), "inlet" (22) and "outlet" (23) at the ends, "walls" (24) the
// floor and roof; the sides y = 0 and y = 1 untagged. The cell size is the
// caller's: gmsh -3 box_ball.geo -clmax H.
SetFactory("OpenCASCADE");
Box(1) = {0, 0, 0, 2, 1, 1};
Sphere(2) = {1, 0.5, 0.5, 0.3};
BooleanFragments{ Volume{1}; Delete; }{ Volume{2}; Delete; }
e = 1e-3;
ball() = Volume In BoundingBox{0.7 - e, 0.2 - e, 0.2 - e, 1.3 + e, 0.8 + e, 0.8 + e};
Physical Volume("ball", 7) = ball();
Physical Volume("shell", 8) = Volume{:};
Physical Volume("shell", 8) -= ball();
Physical Surface("sphere", 21) = Surface In BoundingBox{0.7 - e, 0.2 - e, 0.2 - e, 1.3 + e, 0.8 + e, 0.8 + e};
Physical Surface("inlet", 22) = Surface In BoundingBox{-e, -e, -e, e, 1 + e, 1 + e};
Physical Surface("outlet", 23) = Surface In BoundingBox{2 - e, -e, -e, 2 + e, 1 + e, 1 + e};
Physical Surface("walls", 24) = Surface In BoundingBox{-e, -e, -e, 2 + e, 1 + e, e};
Physical Surface("walls", 24) += Surface In BoundingBox{-e, -e, 1 - e, 2 + e, 1 + e, 1 + e};
