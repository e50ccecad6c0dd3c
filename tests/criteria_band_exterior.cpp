// Tests of criteria/band_exterior.h: distances beyond a narrow band.
#include <catch2/catch.hpp>

#include <openvdb/math/Maps.h>

#include <cmath>
#include <random>

#include "tetstream/criteria/band_exterior.h"
#include "tetstream/criteria/grid_set.h"

namespace tetstream {
namespace {

using Box = BandExterior::Box;

/// The oracle: the least of dist(box, x_v) + |phi_v| over every active voxel
/// below the background and every active tile, by brute force, with square
/// roots (the implementation compares squares).
double least_bound(const openvdb::DoubleGrid& grid, const Box& box) {
    const double background = std::fabs(grid.background());
    double least = std::numeric_limits<double>::infinity();
    auto gap = [&](const openvdb::Vec3d& lo, const openvdb::Vec3d& hi) {
        double sum = 0.0;
        for (int a = 0; a < 3; ++a) {
            const double g = std::max({0.0, lo[a] - box[a + 3], box[a] - hi[a]});
            sum += g * g;
        }
        return std::sqrt(sum);
    };
    for (auto v = grid.cbeginValueOn(); v; ++v) {
        if (!(std::fabs(*v) < background)) continue;
        openvdb::CoordBBox b;
        v.getBoundingBox(b);
        openvdb::Vec3d lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
        for (int c = 0; c < 8; ++c) {
            const openvdb::Coord k((c & 1) ? b.max().x() : b.min().x(), (c & 2) ? b.max().y() : b.min().y(),
                                   (c & 4) ? b.max().z() : b.min().z());
            const openvdb::Vec3d w = grid.indexToWorld(k);
            lo = openvdb::math::minComponent(lo, w);
            hi = openvdb::math::maxComponent(hi, w);
        }
        least = std::min(least, gap(lo, hi) + std::fabs(*v));
    }
    return least;
}

Box point_box(double x, double y, double z) { return {x, y, z, x, y, z}; }

/// reaches() agrees with the oracle wherever the oracle's margin to r is
/// more than rounding; returns how many queries were compared.
int compare_with_oracle(const openvdb::DoubleGrid& grid, const BandExterior& exterior, std::mt19937_64& rng,
                        double lo, double hi, double max_r, int queries) {
    std::uniform_real_distribution<double> coordinate(lo, hi), size(0.0, 0.05 * (hi - lo)), radius(0.0, max_r);
    int compared = 0;
    for (int q = 0; q < queries; ++q) {
        const double x = coordinate(rng), y = coordinate(rng), z = coordinate(rng);
        const bool point = q % 2 == 0;
        const Box box = point ? point_box(x, y, z) : Box{x, y, z, x + size(rng), y + size(rng), z + size(rng)};
        const double r = radius(rng);
        const double least = least_bound(grid, box);
        if (std::fabs(least - r) <= 1e-9 * (1.0 + r)) continue;
        INFO("query " << q << " box " << box[0] << " " << box[1] << " " << box[2] << " r " << r << " least " << least);
        REQUIRE(exterior.reaches(box, r) == (least < r));
        ++compared;
    }
    return compared;
}

}  // namespace

TEST_CASE("band exterior: reaches iff some band voxel bounds the distance below r, as brute force says",
          "[criteria][band_exterior]") {
    GridSet grids;
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.02, 3.0, "phi"));
    const openvdb::DoubleGrid& grid = *grids.fields()[0].scalar;
    const BandExterior exterior(grid);
    CHECK(exterior.block_count() > 0);
    std::mt19937_64 rng(7);
    CHECK(compare_with_oracle(grid, exterior, rng, -0.2, 1.2, 0.4, 400) > 350);
}

TEST_CASE("band exterior: beyond the band of a sphere it bounds the true distance, tightly",
          "[criteria][band_exterior]") {
    const double h = 0.005, radius = 0.3;
    GridSet grids;
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, radius, h, 3.0, "phi"));
    const BandExterior exterior(*grids.fields()[0].scalar);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> unit(-1.0, 1.0), distance(4 * h, 0.15);
    for (int q = 0; q < 200; ++q) {
        // A point at true distance d outside or inside the sphere.
        openvdb::Vec3d direction(unit(rng), unit(rng), unit(rng));
        if (direction.length() < 0.1) continue;
        direction.normalize();
        const double d = distance(rng);
        const double from_center = q % 2 ? radius + d : radius - d;
        if (from_center <= 4 * h) continue;
        const openvdb::Vec3d p = openvdb::Vec3d(0.5) + from_center * direction;
        const double point[3] = {p[0], p[1], p[2]};
        INFO("distance " << d << (q % 2 ? " outside" : " inside"));
        // Never within reach when the surface is farther (the band's values
        // are float roundings of true distances: 1e-6 covers them) ...
        CHECK_FALSE(exterior.reaches(point, d - 1e-6));
        // ... and within a quarter voxel of the truth.
        CHECK(exterior.reaches(point, d + 0.25 * h));
    }
}

TEST_CASE("band exterior: a box that answers no answers for every point inside it at every smaller radius",
          "[criteria][band_exterior]") {
    GridSet grids;
    grids.add(make_sphere_level_set({0.45, 0.5, 0.55}, 0.25, 0.01, 3.0, "phi"));
    const BandExterior exterior(*grids.fields()[0].scalar);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> coordinate(0.0, 1.0), size(0.0, 0.06), unit(0.0, 1.0);
    int settled = 0;
    for (int q = 0; q < 3000; ++q) {
        const double x = coordinate(rng), y = coordinate(rng), z = coordinate(rng);
        const Box box{x, y, z, x + size(rng), y + size(rng), z + size(rng)};
        const double r = 0.08 * unit(rng);
        if (exterior.reaches(box, r)) continue;
        ++settled;
        for (int k = 0; k < 8; ++k) {
            // Points inside the box, its corners among them.
            const double t[3] = {k < 2 ? double(k) : unit(rng), k < 2 ? double(k) : unit(rng),
                                 k < 2 ? double(k) : unit(rng)};
            double p[3];
            for (int a = 0; a < 3; ++a)
                p[a] = k < 2 ? box[a + 3 * k] : box[a] + t[a] * (box[a + 3] - box[a]);
            REQUIRE_FALSE(exterior.reaches(p, r * unit(rng)));
            REQUIRE_FALSE(exterior.reaches(p, r));
        }
    }
    CHECK(settled > 500);
}

TEST_CASE("band exterior: other affine maps, active tiles, and a band with nothing below its background",
          "[criteria][band_exterior]") {
    std::mt19937_64 rng(5);
    SECTION("a rotated, sheared transform") {
        GridSet grids;
        grids.add(make_sphere_level_set({0.0, 0.0, 0.0}, 0.3, 0.02, 3.0, "phi"));
        openvdb::DoubleGrid::Ptr grid = grids.fields()[0].scalar->deepCopy();
        openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
        m.preScale(openvdb::Vec3d(0.02, 0.025, 0.018));
        m.preRotate(openvdb::math::Z_AXIS, 0.4);
        m.preRotate(openvdb::math::X_AXIS, -0.3);
        m.setTranslation(openvdb::Vec3d(0.5, 0.45, 0.52));
        grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
        const BandExterior exterior(*grid);
        CHECK(compare_with_oracle(*grid, exterior, rng, -0.3, 1.3, 0.4, 300) > 250);
    }
    SECTION("active tiles below the background, one larger than a cell") {
        openvdb::DoubleGrid grid(1.0);
        grid.setTransform(openvdb::math::Transform::createLinearTransform(0.01));
        grid.tree().addTile(2, openvdb::Coord(0, 0, 0), 0.2, true);      // 128^3 voxels
        grid.tree().addTile(1, openvdb::Coord(256, 8, 16), 0.05, true);  // 8^3
        grid.tree().setValueOn(openvdb::Coord(-40, 3, 7), 0.5);
        grid.tree().setValueOn(openvdb::Coord(-41, 3, 7), 1.5);  // at the clamp: bounds nothing
        const BandExterior exterior(grid);
        CHECK(exterior.block_count() == 3);
        CHECK(compare_with_oracle(grid, exterior, rng, -1.0, 3.0, 1.5, 300) > 250);
        // Inside the large tile, far from its first voxel's cell.
        const double inside[3] = {1.2, 1.2, 1.2};
        CHECK(exterior.reaches(inside, 0.2001));
        CHECK_FALSE(exterior.reaches(inside, 0.1999));
    }
    SECTION("nothing below the background reaches nothing") {
        openvdb::DoubleGrid grid(0.5);
        grid.tree().setValueOn(openvdb::Coord(1, 2, 3), 0.5);
        const BandExterior exterior(grid);
        CHECK(exterior.block_count() == 0);
        const double p[3] = {1.0, 2.0, 3.0};
        CHECK_FALSE(exterior.reaches(p, 100.0));
    }
}

}  // namespace tetstream
