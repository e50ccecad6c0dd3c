// tetstream tests — independent mesh checks and test meshes.
//
// The conformity checks here use nothing of the engine but its output: leaf
// vertices (position, key) and orientation. A face is identified by its three
// vertex keys; the same key must always come with the same position bits.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "tetstream/core/compensated_sum.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/kuhn_box.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/vertex.h"

namespace tetstream::test {

struct TetMesh {
    std::vector<Vec3> points;
    std::vector<std::array<std::uint32_t, 4>> tets;  // positive

    std::array<Vertex, 4> corners(std::size_t t) const {
        std::array<Vertex, 4> c;
        for (int k = 0; k < 4; ++k)
            c[k] = make_input_vertex(points[tets[t][k]], tets[t][k]);
        return c;
    }
    double volume() const;
};

struct TriMesh {
    std::vector<Vec3> points;
    std::vector<std::array<std::uint32_t, 3>> tris;  // counter-clockwise in the xy plane

    std::array<Vertex, 3> corners(std::size_t t) const {
        std::array<Vertex, 3> c;
        for (int k = 0; k < 3; ++k)
            c[k] = make_input_vertex(points[tris[t][k]], tris[t][k]);
        return c;
    }
};

inline double TetMesh::volume() const {
    CompensatedSum v;
    for (const auto& t : tets)
        v.add(signed_volume(points[t[0]], points[t[1]], points[t[2]], points[t[3]]));
    return v.value();
}

inline TetMesh kuhn_mesh(std::uint32_t n, double jitter, std::uint64_t seed) {
    KuhnBox::Options o;
    o.cells = {n, n, n};
    o.jitter = jitter;
    o.seed = seed;
    const KuhnBox box(o);
    TetMesh m;
    for (std::uint64_t i = 0; i < box.vertex_count(); ++i)
        m.points.push_back(box.vertex_position(i));
    for (std::uint64_t t = 0; t < box.tet_count(); ++t) {
        const auto ids = box.tet(t);
        m.tets.push_back({std::uint32_t(ids[0]), std::uint32_t(ids[1]), std::uint32_t(ids[2]), std::uint32_t(ids[3])});
    }
    return m;
}

/// Delaunay tetrahedralisation of random points in the unit cube by
/// Bowyer-Watson (brute force, test sizes only), without the tetrahedra
/// touching the enclosing super-tetrahedron: a conforming mesh with an
/// irregular boundary, random shapes and no length ties.
inline TetMesh random_delaunay_mesh(int n, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    TetMesh m;
    m.points = {{-50, -50, -50}, {50, -50, -50}, {0, 50, -50}, {0, 0, 50}};
    std::vector<std::array<std::uint32_t, 4>> tets{{0, 1, 2, 3}};
    if (orient3d(m.points[0], m.points[1], m.points[2], m.points[3]) < 0) std::swap(tets[0][2], tets[0][3]);
    auto in_sphere = [&](const std::array<std::uint32_t, 4>& t, const Vec3& p) {
        // Circumcentre by solving the 3x3 system; fine for test data.
        const Vec3 a = m.points[t[0]];
        const Vec3 b = sub(m.points[t[1]], a), c = sub(m.points[t[2]], a), d = sub(m.points[t[3]], a);
        const double det = 2.0 * dot(b, cross(c, d));
        const Vec3 num =
            add(add(scale(cross(c, d), dot(b, b)), scale(cross(d, b), dot(c, c))), scale(cross(b, c), dot(d, d)));
        const Vec3 centre = scale(num, 1.0 / det);
        return squared_distance(centre, sub(p, a)) < dot(centre, centre);
    };
    for (int i = 0; i < n; ++i) {
        const Vec3 p{u(rng), u(rng), u(rng)};
        const auto pi = static_cast<std::uint32_t>(m.points.size());
        m.points.push_back(p);
        std::vector<std::array<std::uint32_t, 4>> keep, bad;
        for (const auto& t : tets)
            (in_sphere(t, p) ? bad : keep).push_back(t);
        std::map<std::array<std::uint32_t, 3>, std::pair<int, std::array<std::uint32_t, 3>>> faces;
        for (const auto& t : bad)
            for (const auto& f : std::array<std::array<int, 3>, 4>{{{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}}}) {
                std::array<std::uint32_t, 3> oriented{t[f[0]], t[f[1]], t[f[2]]};
                auto key = oriented;
                std::sort(key.begin(), key.end());
                auto& slot = faces[key];
                ++slot.first;
                slot.second = oriented;
            }
        for (const auto& [key, value] : faces)
            if (value.first == 1) keep.push_back({value.second[0], value.second[1], value.second[2], pi});
        tets = std::move(keep);
    }
    // Drop the super-tetrahedron and renumber.
    TetMesh out;
    std::vector<std::uint32_t> renumber(m.points.size(), 0);
    for (std::size_t i = 4; i < m.points.size(); ++i) {
        renumber[i] = static_cast<std::uint32_t>(out.points.size());
        out.points.push_back(m.points[i]);
    }
    for (const auto& t : tets) {
        if (t[0] < 4 || t[1] < 4 || t[2] < 4 || t[3] < 4) continue;
        std::array<std::uint32_t, 4> r{renumber[t[0]], renumber[t[1]], renumber[t[2]], renumber[t[3]]};
        const double v = orient3d(out.points[r[0]], out.points[r[1]], out.points[r[2]], out.points[r[3]]);
        if (v < 1e-9) continue;  // slivers at the hull, not needed for the test
        out.tets.push_back(r);
    }
    return out;
}

inline TriMesh grid_tri_mesh(int n, double jitter, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-jitter, jitter);
    TriMesh m;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const double dx = (i == 0 || i == n) ? 0.0 : u(rng), dy = (j == 0 || j == n) ? 0.0 : u(rng);
            m.points.push_back({(i + dx) / n, (j + dy) / n, 0.0});
        }
    auto id = [n](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            m.tris.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.tris.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return m;
}

struct Leaf {
    std::array<Vertex, 4> v;
    std::uint32_t input;
};

/// A refiner's sink: each leaf appended to `out`, tagged with `input`.
struct LeafCollector {
    std::vector<Leaf>* out;
    std::uint32_t input = 0;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        out->push_back({{a, b, c, d}, input});
    }
};

/// The centroid of the given corners of tetrahedron t.
inline Vec3 corner_centroid(const TetMesh& m, std::size_t t, std::initializer_list<int> corners) {
    Vec3 c{0, 0, 0};
    for (const int k : corners)
        c = add(c, m.points[m.tets[t][static_cast<std::size_t>(k)]]);
    return scale(c, 1.0 / double(corners.size()));
}

/// The first tetrahedron of a unit box whose face 0 (opposite corner 0)
/// has its centroid in [0.2, 0.8]^3: an interior face, shared with another.
inline std::size_t first_interior_face_host(const TetMesh& m) {
    for (std::size_t t = 0; t < m.tets.size(); ++t) {
        const Vec3 c = corner_centroid(m, t, {1, 2, 3});
        if (c[0] > 0.2 && c[0] < 0.8 && c[1] > 0.2 && c[1] < 0.8 && c[2] > 0.2 && c[2] < 0.8) return t;
    }
    return 0;
}

/// Whether the box of the corners `v` meets the open ball (centre,
/// radius): a quick "no" for a test that looks inside the simplex.
template <std::size_t N>
bool corner_box_meets_ball(const std::array<const Vertex*, N>& v, const Vec3& center, double radius) {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
        double lo = v[0]->position[k], hi = lo;
        for (const Vertex* x : v) {
            lo = std::min(lo, x->position[k]);
            hi = std::max(hi, x->position[k]);
        }
        const double gap = center[k] < lo ? lo - center[k] : center[k] > hi ? center[k] - hi : 0.0;
        d2 += gap * gap;
    }
    return d2 < radius * radius;
}

/// The least distance of a leaf corner from the sphere (centre, radius).
inline double nearest_corner_to_sphere(const std::vector<Leaf>& leaves, const Vec3& center, double radius) {
    double best = 1e300;
    for (const Leaf& l : leaves)
        for (const Vertex& v : l.v)
            best = std::min(best, std::abs(std::sqrt(squared_distance(v.position, center)) - radius));
    return best;
}

struct LeafTri {
    std::array<Vertex, 3> v;
    std::uint32_t input;
};

struct ConformityReport {
    std::size_t leaves = 0, interior_faces = 0, boundary_faces = 0;
    double leaf_volume = 0.0, input_volume = 0.0;
    double boundary_area = 0.0, input_boundary_area = 0.0;
    std::vector<std::string> errors;  // first few problems
    bool ok() const { return errors.empty(); }
};

namespace detail {
struct KeyHash {
    std::size_t operator()(const std::array<VertexKey, 3>& k) const {
        return k[0].lo ^ (k[1].lo * 0x9e3779b97f4a7c15ULL) ^ (k[2].lo * 0xc2b2ae3d27d4eb4fULL);
    }
    std::size_t operator()(const std::array<VertexKey, 2>& k) const {
        return k[0].lo ^ (k[1].lo * 0x9e3779b97f4a7c15ULL);
    }
    std::size_t operator()(const VertexKey& k) const { return k.lo; }
};
inline void note(ConformityReport& r, const std::string& s) {
    if (r.errors.size() < 10) r.errors.push_back(s);
}
// Sorts keys, returning the parity of the permutation.
template <std::size_t N>
bool sort_keys(std::array<VertexKey, N>& k) {
    bool odd = false;
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = 0; j + 1 < N - i; ++j)
            if (k[j + 1] < k[j]) {
                std::swap(k[j], k[j + 1]);
                odd = !odd;
            }
    return odd;
}
}  // namespace detail

/// Checks that `leaves` (refined from `input`) form a conforming mesh of the
/// same domain: every leaf positive; every face shared by two leaves with
/// opposite orientations or lying on an input boundary face; boundary area
/// and total volume conserved; one position per key and one key per position.
inline ConformityReport check_tet_conformity(const TetMesh& input, const std::vector<Leaf>& leaves) {
    ConformityReport r;
    r.leaves = leaves.size();
    r.input_volume = input.volume();
    constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

    // Input boundary faces: (sorted global ids) -> (tet, local face).
    std::map<std::array<std::uint32_t, 3>, std::pair<int, std::array<std::uint32_t, 2>>> input_faces;
    for (std::uint32_t t = 0; t < input.tets.size(); ++t)
        for (std::uint32_t f = 0; f < 4; ++f) {
            std::array<std::uint32_t, 3> k{input.tets[t][kFace[f][0]], input.tets[t][kFace[f][1]],
                                           input.tets[t][kFace[f][2]]};
            std::sort(k.begin(), k.end());
            auto& slot = input_faces[k];
            ++slot.first;
            slot.second = {t, f};
        }
    std::map<std::pair<std::uint32_t, std::uint32_t>, double> boundary_area_by_face;  // input (tet, face) -> leaf area
    for (const auto& [k, v] : input_faces)
        if (v.first == 1) {
            const auto& t = input.tets[v.second[0]];
            const auto* f = kFace[v.second[1]];
            const double a = triangle_area(input.points[t[f[0]]], input.points[t[f[1]]], input.points[t[f[2]]]);
            r.input_boundary_area += a;
            boundary_area_by_face[{v.second[0], v.second[1]}] = 0.0;
        }

    std::unordered_map<VertexKey, Vec3, detail::KeyHash> position_of;
    std::map<Vec3, VertexKey> key_of;
    struct FaceUse {
        int count = 0;
        bool odd = false;
        std::size_t leaf = 0;
        int local = 0;
    };
    std::unordered_map<std::array<VertexKey, 3>, FaceUse, detail::KeyHash> faces;
    CompensatedSum leaf_volume;
    for (std::size_t l = 0; l < leaves.size(); ++l) {
        const auto& v = leaves[l].v;
        const double vol = signed_volume(v[0].position, v[1].position, v[2].position, v[3].position);
        if (!(vol > 0.0))
            detail::note(r, "leaf " + std::to_string(l) + " is not positive (volume " + std::to_string(vol) + ")");
        leaf_volume.add(vol);
        for (const auto& x : v) {
            auto [it, fresh] = position_of.emplace(x.key, x.position);
            if (!fresh && it->second != x.position) detail::note(r, "one key, two positions");
            auto [it2, fresh2] = key_of.emplace(x.position, x.key);
            if (!fresh2 && !(it2->second == x.key)) detail::note(r, "one position, two keys");
        }
        for (int f = 0; f < 4; ++f) {
            std::array<VertexKey, 3> k{v[kFace[f][0]].key, v[kFace[f][1]].key, v[kFace[f][2]].key};
            const bool odd = detail::sort_keys(k);
            FaceUse& use = faces[k];
            if (use.count == 1 && use.odd == odd) detail::note(r, "a face is shared by two leaves on the same side");
            ++use.count;
            use.odd = odd;
            use.leaf = l;
            use.local = f;
        }
    }
    r.leaf_volume = leaf_volume.value();
    for (const auto& [k, use] : faces) {
        if (use.count > 2) detail::note(r, "a face is shared by " + std::to_string(use.count) + " leaves");
        if (use.count == 2) ++r.interior_faces;
        if (use.count != 1) continue;
        ++r.boundary_faces;
        // A boundary face must lie in a boundary face of the input tetrahedron it came from.
        const Leaf& leaf = leaves[use.leaf];
        const auto& t = input.tets[leaf.input];
        const Vec3 p[3] = {leaf.v[kFace[use.local][0]].position, leaf.v[kFace[use.local][1]].position,
                           leaf.v[kFace[use.local][2]].position};
        bool found = false;
        for (std::uint32_t f = 0; f < 4 && !found; ++f) {
            std::array<std::uint32_t, 3> ik{t[kFace[f][0]], t[kFace[f][1]], t[kFace[f][2]]};
            std::sort(ik.begin(), ik.end());
            if (input_faces[ik].first != 1) continue;
            const Vec3 &a = input.points[t[kFace[f][0]]], &b = input.points[t[kFace[f][1]]],
                       &c = input.points[t[kFace[f][2]]];
            const Vec3 n = cross(sub(b, a), sub(c, a));
            const double scale_n = norm(n);
            bool on = true;
            for (const Vec3& q : p) {
                const double dist = dot(sub(q, a), n) / scale_n;
                // inside the triangle: barycentric signs with the face normal
                const double w0 = dot(cross(sub(b, q), sub(c, q)), n), w1 = dot(cross(sub(c, q), sub(a, q)), n),
                             w2 = dot(cross(sub(a, q), sub(b, q)), n);
                const double tol = 1e-12 * scale_n * scale_n;
                if (std::fabs(dist) > 1e-12 * std::sqrt(scale_n) || w0 < -tol || w1 < -tol || w2 < -tol) on = false;
            }
            if (on) {
                found = true;
                boundary_area_by_face[{leaf.input, f}] += triangle_area(p[0], p[1], p[2]);
            }
        }
        if (!found) detail::note(r, "an unshared leaf face lies on no input boundary face (a crack)");
        r.boundary_area += triangle_area(p[0], p[1], p[2]);
    }
    for (const auto& [face, area] : boundary_area_by_face) {
        const auto& t = input.tets[face.first];
        const auto* f = kFace[face.second];
        const double want = triangle_area(input.points[t[f[0]]], input.points[t[f[1]]], input.points[t[f[2]]]);
        if (std::fabs(area - want) > 1e-12 * (want + 1e-300) + 1e-15)
            detail::note(r, "leaf faces cover input boundary face of tet " + std::to_string(face.first) +
                                " with area " + std::to_string(area) + " instead of " + std::to_string(want));
    }
    if (std::fabs(r.leaf_volume - r.input_volume) > 1e-12 * r.input_volume) detail::note(r, "volume not conserved");
    return r;
}

/// The same for triangle meshes in the xy plane: every leaf counter-clockwise,
/// every leaf edge shared by two leaves in opposite directions or on an input
/// boundary edge, boundary length and area conserved.
inline ConformityReport check_tri_conformity(const TriMesh& input, const std::vector<LeafTri>& leaves) {
    ConformityReport r;
    r.leaves = leaves.size();
    auto area2 = [](const Vec3& a, const Vec3& b, const Vec3& c) {
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    };
    for (const auto& t : input.tris)
        r.input_volume += 0.5 * area2(input.points[t[0]], input.points[t[1]], input.points[t[2]]);
    std::map<std::array<std::uint32_t, 2>, int> input_edges;
    for (const auto& t : input.tris)
        for (int e = 0; e < 3; ++e) {
            std::array<std::uint32_t, 2> k{t[e], t[(e + 1) % 3]};
            std::sort(k.begin(), k.end());
            ++input_edges[k];
        }
    for (const auto& [k, c] : input_edges)
        if (c == 1) r.input_boundary_area += norm(sub(input.points[k[0]], input.points[k[1]]));
    std::unordered_map<std::array<VertexKey, 2>, std::pair<int, bool>, detail::KeyHash> edges;
    std::unordered_map<std::array<VertexKey, 2>, std::pair<Vec3, Vec3>, detail::KeyHash> edge_points;
    for (std::size_t l = 0; l < leaves.size(); ++l) {
        const auto& v = leaves[l].v;
        const double a = 0.5 * area2(v[0].position, v[1].position, v[2].position);
        if (!(a > 0.0)) detail::note(r, "leaf triangle " + std::to_string(l) + " is not counter-clockwise");
        r.leaf_volume += a;
        for (int e = 0; e < 3; ++e) {
            std::array<VertexKey, 2> k{v[e].key, v[(e + 1) % 3].key};
            const bool odd = detail::sort_keys(k);
            auto& use = edges[k];
            if (use.first == 1 && use.second == odd) detail::note(r, "an edge is used twice in the same direction");
            ++use.first;
            use.second = odd;
            edge_points[k] = {v[e].position, v[(e + 1) % 3].position};
        }
    }
    for (const auto& [k, use] : edges) {
        if (use.first > 2) detail::note(r, "an edge is shared by more than two leaves");
        if (use.first == 2) ++r.interior_faces;
        if (use.first != 1) continue;
        ++r.boundary_faces;
        const auto& [p, q] = edge_points[k];
        r.boundary_area += norm(sub(p, q));
        // On the boundary of the unit square.
        auto on_side = [](const Vec3& x, int axis, double value) { return x[axis] == value; };
        bool on = false;
        for (int axis = 0; axis < 2; ++axis)
            for (double value : {0.0, 1.0})
                on = on || (on_side(p, axis, value) && on_side(q, axis, value));
        if (!on) detail::note(r, "an unshared leaf edge is not on the input boundary (a crack)");
    }
    if (std::fabs(r.leaf_volume - r.input_volume) > 1e-12 * r.input_volume) detail::note(r, "area not conserved");
    if (std::fabs(r.boundary_area - r.input_boundary_area) > 1e-12 * r.input_boundary_area)
        detail::note(r, "boundary length not conserved");
    return r;
}

/// Split decisions from a hash of the edge's endpoint keys: arbitrary, but a
/// function of the edge, as the engine requires.
struct HashCriterion {
    std::uint64_t salt = 1;
    unsigned one_in = 3;
    bool operator()(const Vertex& a, const Vertex& b) const {
        const VertexKey m = midpoint_key(a.key, b.key);  // a < b: canonical order
        return (tetstream::detail::fmix64(m.lo ^ salt) % one_in) == 0;
    }
    /// True iff it splits none of the six edges of (c0, c1, c2, c3): what a
    /// settling criterion built on it may claim (splits_no_edge,
    /// core/criterion.h). Not that member itself: the plain hash settles
    /// nothing.
    bool splits_none(const Vertex& c0, const Vertex& c1, const Vertex& c2, const Vertex& c3) const {
        const Vertex* c[4] = {&c0, &c1, &c2, &c3};
        for (const auto& e : kTetEdgeCorners) {
            const Vertex& a = *c[e[0]];
            const Vertex& b = *c[e[1]];
            if (a.key < b.key ? (*this)(a, b) : (*this)(b, a)) return false;
        }
        return true;
    }
};

/// HashCriterion settling the inputs whose six edges it splits none of.
struct SettlingHashCriterion {
    HashCriterion hash;
    bool operator()(const Vertex& a, const Vertex& b) const { return hash(a, b); }
    bool splits_no_edge(const Vertex& c0, const Vertex& c1, const Vertex& c2, const Vertex& c3) const {
        return hash.splits_none(c0, c1, c2, c3);
    }
};

}  // namespace tetstream::test
