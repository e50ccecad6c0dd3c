// Tests of criteria/grid_inner_points.h: Fig. 4's face and volume tests
// read from a grid. The leaf value bounds never rule out a box that holds
// a sample past the level; a face or tetrahedron whose corners lie outside
// a small sphere that passes through it gets a point inside the sphere and
// strictly inside the face or tetrahedron; a face an edge already sees, a
// face too small and a sliver get none.
#include <openvdb/openvdb.h>
#include <catch2/catch.hpp>
#include <random>

#include "tetstream/criteria/grid_inner_points.h"
#include "tetstream/criteria/grid_set.h"

using namespace tetstream;

namespace {

constexpr double kVoxel = 0.004;
const Vec3 kCenter{0.5, 0.5, 0.5};
constexpr double kRadius = 0.02;

const Field& small_sphere() {
    static const Field f = make_sphere_level_set({kCenter[0], kCenter[1], kCenter[2]}, kRadius, kVoxel, 3.0, "phi");
    return f;
}

GridLevel level_of(const Field& f) {
    return {f.scalar.get(), 0.0, f.voxel, std::make_shared<const LeafValueBounds>(*f.scalar)};
}

Vertex at(const Vec3& p, std::uint64_t id) {
    return make_input_vertex(p, static_cast<std::uint32_t>(id));
}

double sample(const Field& f, const Vec3& x) {
    auto acc = f.scalar->getConstAccessor();
    openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> s(
        acc, f.scalar->transform());
    return s.wsSample(openvdb::Vec3d(x[0], x[1], x[2]));
}

}  // namespace

TEST_CASE("grid_inner_points: the leaf bounds never rule out a box with a sample past the level",
          "[criteria][grid_inner_points]") {
    const Field& f = small_sphere();
    const LeafValueBounds bounds(*f.scalar);
    auto acc = f.scalar->getConstAccessor();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> corner(0.44, 0.56), size(0.001, 0.03);
    int ruled_out = 0, kept = 0;
    for (int trial = 0; trial < 400; ++trial) {
        const Vec3 lo{corner(rng), corner(rng), corner(rng)};
        const Vec3 hi{lo[0] + size(rng), lo[1] + size(rng), lo[2] + size(rng)};
        for (const bool above : {false, true}) {
            if (bounds.may_reach(lo, hi, 0.0, above, acc)) {
                ++kept;
                continue;
            }
            ++ruled_out;
            // Then no sample of a dense lattice over the box is past the level.
            for (int i = 0; i <= 6; ++i)
                for (int j = 0; j <= 6; ++j)
                    for (int k = 0; k <= 6; ++k) {
                        const Vec3 x{lo[0] + (hi[0] - lo[0]) * i / 6, lo[1] + (hi[1] - lo[1]) * j / 6,
                                     lo[2] + (hi[2] - lo[2]) * k / 6};
                        const double v = sample(f, x);
                        CHECK((above ? v >= 0.0 : v < 0.0) == false);
                    }
        }
    }
    CHECK(ruled_out > 100);  // the test rules out boxes away from the sphere
    CHECK(kept > 100);
    // A box about the centre holds samples below 0, and outside ones above.
    CHECK(bounds.may_reach({0.495, 0.495, 0.495}, {0.505, 0.505, 0.505}, 0.0, false, acc));
    CHECK_FALSE(bounds.may_reach({0.1, 0.1, 0.1}, {0.2, 0.2, 0.2}, 0.0, false, acc));
}

TEST_CASE("grid_inner_points: a face or tetrahedron round a small sphere gets a point inside both",
          "[criteria][grid_inner_points]") {
    const Field& f = small_sphere();
    GridInnerPoints test({level_of(f)}, 0.005);
    // A face through the centre, corners 0.1 away: no edge meets the sphere.
    const Vertex a = at({0.4, 0.45, 0.5}, 1), b = at({0.6, 0.45, 0.5}, 2), c = at({0.5, 0.62, 0.5}, 3);
    Vec3 p{};
    REQUIRE(test.face_point(a, b, c, p));
    CHECK(sample(f, p) < 0.0);
    CHECK(p[2] == 0.5);  // in the face's plane (z = 0.5 exactly: weights sum to 1)
    CHECK(std::sqrt(squared_distance(p, kCenter)) < kRadius);
    const Vertex d = at({0.5, 0.5, 0.62}, 4);
    // (a, b, c, d) is positive: d above the face's normal side.
    REQUIRE(orient3d(a.position, b.position, c.position, d.position) != 0.0);
    Vec3 q{};
    REQUIRE(test.inner_point(a, b, c, d, q));
    CHECK(sample(f, q) < 0.0);
    for (int k = 0; k < 4; ++k) {
        std::array<Vec3, 4> t{a.position, b.position, c.position, d.position};
        const double whole = orient3d(t[0], t[1], t[2], t[3]);
        t[std::size_t(k)] = q;
        CHECK(orient3d(t[0], t[1], t[2], t[3]) * whole > 0.0);  // strictly inside
    }
    // The same corners in the same order give the same point, bit for bit.
    Vec3 again{};
    REQUIRE(test.face_point(a, b, c, again));
    CHECK(again == p);
    CHECK(test.samples() > 0);
}

TEST_CASE("grid_inner_points: no point where an edge sees the level, on a small face or on a sliver",
          "[criteria][grid_inner_points]") {
    const Field& f = small_sphere();
    GridInnerPoints test({level_of(f)}, 0.005);
    Vec3 p{};
    // A corner inside the sphere: the edges see it.
    CHECK_FALSE(test.face_point(at(kCenter, 1), at({0.6, 0.45, 0.5}, 2), at({0.5, 0.62, 0.5}, 3), p));
    // Far from the sphere: nothing to find.
    CHECK_FALSE(test.face_point(at({0.1, 0.1, 0.1}, 1), at({0.2, 0.1, 0.1}, 2), at({0.1, 0.2, 0.1}, 3), p));
    // A face whose least altitude is below the least size.
    GridInnerPoints coarse({level_of(f)}, 0.5);
    CHECK_FALSE(coarse.face_point(at({0.4, 0.45, 0.5}, 1), at({0.6, 0.45, 0.5}, 2), at({0.5, 0.62, 0.5}, 3), p));
    // A sliver across the sphere, corners outside: altitude 0.015 over a
    // longest edge of 0.2, below kLeastShape.
    CHECK_FALSE(test.face_point(at({0.4, 0.49, 0.5}, 1), at({0.6, 0.49, 0.5}, 2), at({0.5, 0.475, 0.5}, 3), p));
}

TEST_CASE("grid_inner_points: the leaf bounds change the samples taken, never the answer or the point",
          "[criteria][grid_inner_points]") {
    const Field& f = small_sphere();
    GridInnerPoints bounded({level_of(f)}, 0.001), unbounded({{f.scalar.get(), 0.0, f.voxel, nullptr}}, 0.001);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> near(0.42, 0.58);
    int fired = 0;
    for (std::uint64_t trial = 0; trial < 300; ++trial) {
        const Vertex a = at({near(rng), near(rng), near(rng)}, 3 * trial),
                     b = at({near(rng), near(rng), near(rng)}, 3 * trial + 1),
                     c = at({near(rng), near(rng), near(rng)}, 3 * trial + 2);
        Vec3 p{}, q{};
        const bool one = bounded.face_point(a, b, c, p), two = unbounded.face_point(a, b, c, q);
        REQUIRE(one == two);
        if (one) CHECK(p == q);
        fired += one;
    }
    CHECK(fired > 0);
    CHECK(bounded.samples() < unbounded.samples());
}
