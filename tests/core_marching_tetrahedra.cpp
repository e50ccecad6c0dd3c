// Tests of core/marching_tetrahedra.h: the case table against geometry.
// For every case, random positively oriented tetrahedra with random values
// of that sign pattern: exactly the edges whose corners differ are cut,
// each once, in a cycle whose consecutive edges share a face, and the cut
// faces the side where the linear interpolant grows.
#include <bit>
#include <catch2/catch.hpp>
#include <random>

#include "tetstream/core/geometry.h"
#include "tetstream/core/marching_tetrahedra.h"

using namespace tetstream;

namespace {

/// The gradient of the linear interpolant of f over the tetrahedron p.
Vec3 gradient(const std::array<Vec3, 4>& p, const std::array<double, 4>& f) {
    // Solve J^T g = df, J's columns the edges from corner 0.
    const Vec3 e1 = sub(p[1], p[0]), e2 = sub(p[2], p[0]), e3 = sub(p[3], p[0]);
    const double det = orient3d(p[0], p[1], p[2], p[3]);
    const Vec3 c23 = cross(e2, e3), c31 = cross(e3, e1), c12 = cross(e1, e2);
    Vec3 g{0, 0, 0};
    g = add(g, scale(c23, (f[1] - f[0]) / det));
    g = add(g, scale(c31, (f[2] - f[0]) / det));
    g = add(g, scale(c12, (f[3] - f[0]) / det));
    return g;
}

Vec3 cut_point(const std::array<Vec3, 4>& p, const std::array<double, 4>& f, int edge) {
    const int a = kTetEdgeCorners[edge][0], b = kTetEdgeCorners[edge][1];
    const double t = iso_fraction(f[a], f[b], 0.0);
    return add(p[a], scale(sub(p[b], p[a]), t));
}

bool share_a_face(int e, int g) {
    for (int f = 0; f < 4; ++f)
        if ((tet_face_edge_mask(f) >> e & 1u) && (tet_face_edge_mask(f) >> g & 1u)) return true;
    return false;
}

}  // namespace

TEST_CASE("marching_tetrahedra: every case cuts the right edges, in a cycle, facing up the gradient",
          "[core][marching_tetrahedra]") {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> coord(-1.0, 1.0), size(0.05, 2.0);
    for (unsigned mask = 0; mask < 16; ++mask) {
        INFO("mask " << mask);
        const IsoPolygon& poly = iso_polygon(mask);
        const int inside = std::popcount(mask);
        CHECK(poly.count == (inside == 0 || inside == 4 ? 0 : inside == 2 ? 4 : 3));
        unsigned cut = 0;
        for (int k = 0; k < poly.count; ++k)
            cut |= 1u << poly.edges[k];
        for (int e = 0; e < 6; ++e) {
            const bool differ = (mask >> kTetEdgeCorners[e][0] & 1u) != (mask >> kTetEdgeCorners[e][1] & 1u);
            CHECK(bool(cut >> e & 1u) == differ);
        }
        CHECK(std::popcount(cut) == poly.count);
        for (int k = 0; k < poly.count; ++k)
            CHECK(share_a_face(poly.edges[k], poly.edges[(k + 1) % poly.count]));
        for (int trial = 0; trial < 200 && poly.count; ++trial) {
            std::array<Vec3, 4> p;
            for (Vec3& x : p)
                x = {coord(rng), coord(rng), coord(rng)};
            if (orient3d(p[0], p[1], p[2], p[3]) < 0) std::swap(p[2], p[3]);
            if (std::abs(orient3d(p[0], p[1], p[2], p[3])) < 1e-3) continue;
            std::array<double, 4> f;
            for (int i = 0; i < 4; ++i)
                f[i] = (mask >> i & 1u) ? -size(rng) : size(rng);
            REQUIRE(iso_inside_mask(f, 0.0) == mask);
            const Vec3 g = gradient(p, f);
            std::array<Vec3, 4> q;
            for (int k = 0; k < poly.count; ++k)
                q[k] = cut_point(p, f, poly.edges[k]);
            // Both triangulations of a quadrilateral (either diagonal) face the gradient.
            for (int first = 0; first < (poly.count == 4 ? 2 : 1); ++first) {
                const Vec3 a = q[first], b = q[first + 1], c = q[(first + 2) % poly.count];
                CHECK(dot(cross(sub(b, a), sub(c, a)), g) > 0);
            }
            for (int k = 0; k < poly.count; ++k) {
                const int e = poly.edges[k];
                const double t = iso_fraction(f[kTetEdgeCorners[e][0]], f[kTetEdgeCorners[e][1]], 0.0);
                CHECK(t >= 0.0);
                CHECK(t <= 1.0);
            }
        }
    }
}

TEST_CASE("marching_tetrahedra: a value at the iso-value is outside, so a corner on the level set cuts nothing alone",
          "[core][marching_tetrahedra]") {
    CHECK(iso_inside_mask({0.0, 1.0, 2.0, 3.0}, 0.0) == 0u);
    CHECK(iso_inside_mask({-1.0, 0.0, 0.0, 0.0}, 0.0) == 1u);
    CHECK(iso_polygon(iso_inside_mask({-1.0, 0.0, 0.0, 0.0}, 0.0)).count == 3);
    // The cut of the edge from -1 to 0 is the corner at 0: fraction 1.
    CHECK(iso_fraction(-1.0, 0.0, 0.0) == 1.0);
}
