// Tests of core/kuhn_box.h: the built-in input mesh.
#include <catch2/catch.hpp>
#include <map>

#include "mesh_check.h"
#include "tetstream/core/kuhn_box.h"

using namespace tetstream;

TEST_CASE("kuhn_box: counts, positive tetrahedra, exact volume, conforming", "[core][kuhn_box]") {
    KuhnBox::Options o;
    o.cells = {3, 4, 5};
    o.jitter = 0.15;
    o.seed = 9;
    const KuhnBox box(o);
    CHECK(box.tet_count() == 6 * 60);
    CHECK(box.vertex_count() == 4 * 5 * 6);
    double volume = 0.0;
    std::map<std::array<std::uint64_t, 3>, int> faces;
    for (std::uint64_t t = 0; t < box.tet_count(); ++t) {
        const auto v = box.tet_vertices(t);
        const double vol = signed_volume(v[0].position, v[1].position, v[2].position, v[3].position);
        REQUIRE(vol > 0.0);
        volume += vol;
        const auto ids = box.tet(t);
        for (int f = 0; f < 4; ++f) {
            std::array<std::uint64_t, 3> k{};
            int n = 0;
            for (int i = 0; i < 4; ++i)
                if (i != f) k[n++] = ids[i];
            std::sort(k.begin(), k.end());
            ++faces[k];
        }
    }
    CHECK(volume == Approx(1.0).epsilon(1e-13));
    int boundary = 0;
    for (const auto& [k, c] : faces) {
        REQUIRE(c <= 2);
        boundary += c == 1;
    }
    CHECK(boundary == 2 * 2 * (3 * 4 + 4 * 5 + 3 * 5));  // two triangles per boundary square
    // Boundary vertices stay on their faces.
    for (std::uint64_t i = 0; i < box.vertex_count(); ++i) {
        const Vec3 p = box.vertex_position(i);
        for (int a = 0; a < 3; ++a)
            REQUIRE((p[a] >= 0.0 && p[a] <= 1.0));
    }
    CHECK(box.vertex_position(box.vertex_index(3, 4, 5)) == Vec3{1.0, 1.0, 1.0});
}

TEST_CASE("kuhn_box: no jitter within the limit can invert a tetrahedron", "[core][kuhn_box]") {
    // Orientation is affine in each vertex, so its minimum over the jitter
    // boxes is at a corner of each: enumerate all 8^4 corner choices.
    KuhnBox::Options o;
    const KuhnBox unit(o);
    for (int p = 0; p < 6; ++p) {
        const auto ids = unit.tet(p);
        std::array<Vec3, 4> base;
        for (int i = 0; i < 4; ++i)
            base[i] = unit.vertex_position(ids[i]);
        double worst = 1e300;
        for (int combo = 0; combo < 4096; ++combo) {
            std::array<Vec3, 4> q = base;
            for (int i = 0; i < 4; ++i)
                for (int a = 0; a < 3; ++a)
                    q[i][a] += ((combo >> (3 * i + a)) & 1 ? 0.15 : -0.15);
            worst = std::min(worst, orient3d(q[0], q[1], q[2], q[3]));
        }
        CHECK(worst == Approx(0.1).margin(1e-12));
    }
}

TEST_CASE("kuhn_box: bad options are rejected", "[core][kuhn_box]") {
    KuhnBox::Options o;
    o.jitter = 0.2;
    CHECK_THROWS_AS(KuhnBox(o), SettingError);
    o.jitter = 0.0;
    o.cells = {0, 1, 1};
    CHECK_THROWS_AS(KuhnBox(o), SettingError);
}
