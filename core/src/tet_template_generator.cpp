// tetstream — generator of the tetrahedron subdivision templates
// (Ruprecht & Müller 1998, §3; see tet_template_generator.h).
#include "tetstream/core/tet_template_generator.h"

#include <algorithm>
#include <bit>
#include <cstdio>
#include <sstream>

#include "tetstream/core/geometry.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/triangle_templates.h"

namespace tetstream {
namespace {

using IVec = std::array<std::int64_t, 3>;

// A regular tetrahedron, positive, coordinates divisible by 2 so that every
// midpoint is an integer point too.
constexpr std::array<IVec, 4> kCorners{{{0, 0, 0}, {4, 4, 0}, {0, 4, 4}, {4, 0, 4}}};

IVec reference_point(int p) {
    if (p < 4) return kCorners[p];
    const auto& e = kTetEdgeCorners[p - 4];
    IVec r;
    for (int i = 0; i < 3; ++i)
        r[i] = (kCorners[e[0]][i] + kCorners[e[1]][i]) / 2;
    return r;
}

std::int64_t orient(int a, int b, int c, int d) {
    const IVec pa = reference_point(a), pb = reference_point(b), pc = reference_point(c), pd = reference_point(d);
    const std::int64_t u[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    const std::int64_t v[3] = {pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]};
    const std::int64_t w[3] = {pd[0] - pa[0], pd[1] - pa[1], pd[2] - pa[2]};
    return w[0] * (u[1] * v[2] - u[2] * v[1]) + w[1] * (u[2] * v[0] - u[0] * v[2]) + w[2] * (u[0] * v[1] - u[1] * v[0]);
}

// An oriented triangle: its sorted points in 4-bit fields and a parity bit.
using OrientedTri = std::uint32_t;
constexpr OrientedTri kFlip = 1u << 12;

OrientedTri oriented_tri(int a, int b, int c) {
    int p[3] = {a, b, c};
    unsigned parity = 0;
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2 - i; ++j)
            if (p[j] > p[j + 1]) {
                std::swap(p[j], p[j + 1]);
                parity ^= 1u;
            }
    return static_cast<OrientedTri>(p[0] << 8 | p[1] << 4 | p[2]) | (parity ? kFlip : 0u);
}

std::array<OrientedTri, 4> outward_faces(const LocalTet& t) {
    std::array<OrientedTri, 4> f{};
    for (int i = 0; i < 4; ++i) {
        const auto& c = kTetFaceCorners[i];
        f[i] = oriented_tri(t[c[0]], t[c[1]], t[c[2]]);
    }
    return f;
}

// The outward triangles of the parent's boundary prescribed by the triangle
// rule, in tet-local points.
std::vector<OrientedTri> prescribed_boundary(unsigned mask, unsigned diagonal_bits) {
    std::vector<OrientedTri> out;
    for (int f = 0; f < 4; ++f) {
        unsigned face_mask = 0;
        for (int k = 0; k < 3; ++k)
            if (mask >> kTetFaceEdges[f][k] & 1u) face_mask |= 1u << k;
        int longer = 0;
        if (std::popcount(face_mask) == 2) {
            int first = -1, second = -1;
            for (int k = 0; k < 3; ++k)
                if (face_mask >> k & 1u) (first < 0 ? first : second) = k;
            longer = (diagonal_bits >> f & 1u) ? second : first;
        }
        const TriSplitTemplate& t = kTriTemplates[face_mask][longer];
        auto to_tet_local = [f](int p) {
            return p < 3 ? static_cast<int>(kTetFaceCorners[f][p]) : 4 + kTetFaceEdges[f][p - 3];
        };
        for (int c = 0; c < t.child_count; ++c)
            out.push_back(oriented_tri(to_tet_local(t.children[c][0]), to_tet_local(t.children[c][1]),
                                       to_tet_local(t.children[c][2])));
    }
    return out;
}

struct Candidate {
    LocalTet tet;
    std::array<OrientedTri, 4> faces;
    std::int64_t volume;
};

class SubdivisionSearch {
public:
    SubdivisionSearch(unsigned mask, unsigned diagonal_bits) {
        std::vector<int> points = {0, 1, 2, 3};
        for (int e = 0; e < 6; ++e)
            if (mask >> e & 1u) points.push_back(4 + e);
        total_volume_ = orient(0, 1, 2, 3);
        const int n = static_cast<int>(points.size());
        for (int i = 0; i < n; ++i)
            for (int j = i + 1; j < n; ++j)
                for (int k = j + 1; k < n; ++k)
                    for (int l = k + 1; l < n; ++l) {
                        LocalTet t{static_cast<std::uint8_t>(points[i]), static_cast<std::uint8_t>(points[j]),
                                   static_cast<std::uint8_t>(points[k]), static_cast<std::uint8_t>(points[l])};
                        std::int64_t v = orient(t[0], t[1], t[2], t[3]);
                        if (v == 0) continue;
                        if (v < 0) {
                            std::swap(t[2], t[3]);
                            v = -v;
                        }
                        if (has_split_parent_edge(t, mask)) continue;
                        candidates_.push_back({t, outward_faces(t), v});
                    }
        demands_ = prescribed_boundary(mask, diagonal_bits);
    }

    std::vector<std::vector<LocalTet>> run() {
        search(0);
        return std::move(solutions_);
    }

private:
    static bool has_split_parent_edge(const LocalTet& t, unsigned mask) {
        for (int a = 0; a < 4; ++a)
            for (int b = a + 1; b < 4; ++b)
                if (t[a] < 4 && t[b] < 4 && (mask >> tet_edge_of(t[a], t[b]) & 1u)) return true;
        return false;
    }

    static bool contains(const std::vector<OrientedTri>& v, OrientedTri x) {
        return std::find(v.begin(), v.end(), x) != v.end();
    }

    // Demand-driven: the smallest open triangle must be the outward face of
    // exactly one child, so each subdivision is found exactly once.
    void search(std::int64_t volume) {
        if (demands_.empty()) {
            if (volume == total_volume_) {
                std::vector<LocalTet> s = chosen_;
                std::sort(s.begin(), s.end());
                solutions_.push_back(std::move(s));
            }
            return;
        }
        const OrientedTri open = *std::min_element(demands_.begin(), demands_.end());
        for (const Candidate& c : candidates_) {
            if (!std::count(c.faces.begin(), c.faces.end(), open)) continue;
            if (volume + c.volume > total_volume_) continue;
            const auto saved_demands = demands_;
            const auto saved_closed = closed_;
            bool ok = true;
            for (OrientedTri g : c.faces) {
                auto it = std::find(demands_.begin(), demands_.end(), g);
                if (it != demands_.end()) {
                    demands_.erase(it);
                    closed_.push_back(g & ~kFlip);
                } else if (contains(demands_, g ^ kFlip) || contains(closed_, g & ~kFlip)) {
                    ok = false;  // another child already lies on this side of g
                    break;
                } else {
                    demands_.push_back(g ^ kFlip);
                }
            }
            if (ok) {
                chosen_.push_back(c.tet);
                search(volume + c.volume);
                chosen_.pop_back();
            }
            demands_ = saved_demands;
            closed_ = saved_closed;
        }
    }

    std::vector<Candidate> candidates_;
    std::vector<OrientedTri> demands_;
    std::vector<OrientedTri> closed_;
    std::vector<LocalTet> chosen_;
    std::vector<std::vector<LocalTet>> solutions_;
    std::int64_t total_volume_ = 0;
};

double worst_radius_ratio(const std::vector<LocalTet>& children) {
    double worst = 1.0;
    for (const LocalTet& t : children) {
        Vec3 p[4];
        for (int i = 0; i < 4; ++i) {
            const IVec r = reference_point(t[i]);
            p[i] = {static_cast<double>(r[0]), static_cast<double>(r[1]), static_cast<double>(r[2])};
        }
        worst = std::min(worst, radius_ratio(p[0], p[1], p[2], p[3]));
    }
    return worst;
}

bool has_edge(const std::vector<LocalTet>& children, int p, int q) {
    for (const LocalTet& t : children)
        for (const auto& e : kTetEdgeCorners)
            if ((t[e[0]] == p && t[e[1]] == q) || (t[e[0]] == q && t[e[1]] == p)) return true;
    return false;
}

// The best-shaped of `solutions` (see header), or nullptr.
const std::vector<LocalTet>* pick(const std::vector<std::vector<LocalTet>>& solutions) {
    const std::vector<LocalTet>* best = nullptr;
    double best_quality = -1.0;
    for (const auto& s : solutions) {
        const double q = worst_radius_ratio(s);
        // Quality compared with a relative margin so that round-off in
        // radius_ratio cannot decide between equally shaped choices.
        if (!best || q > best_quality * (1 + 1e-9) || (q >= best_quality * (1 - 1e-9) && s < *best)) {
            if (!best || q > best_quality * (1 + 1e-9)) best_quality = q;
            best = &s;
        }
    }
    return best;
}

TetSplitTemplate make_template(const std::vector<LocalTet>& children) {
    TetSplitTemplate t;
    t.child_count = static_cast<std::uint8_t>(children.size());
    for (std::size_t c = 0; c < children.size(); ++c)
        t.children[c] = children[c];
    derive_template_edges(t);
    return t;
}

}  // namespace

void derive_template_edges(TetSplitTemplate& t) {
    std::vector<std::array<std::uint8_t, 2>> edges;
    for (int c = 0; c < t.child_count; ++c)
        for (const auto& e : kTetEdgeCorners) {
            std::uint8_t p = t.children[c][e[0]], q = t.children[c][e[1]];
            if (p > q) std::swap(p, q);
            if (q < 4) continue;  // a parent edge
            edges.push_back({p, q});
        }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    t.new_edge_count = static_cast<std::uint8_t>(edges.size());
    t.new_edges = {};
    for (std::size_t i = 0; i < edges.size(); ++i)
        t.new_edges[i] = edges[i];
    t.child_edge = {};
    for (int c = 0; c < t.child_count; ++c)
        for (int k = 0; k < 6; ++k) {
            std::uint8_t p = t.children[c][kTetEdgeCorners[k][0]], q = t.children[c][kTetEdgeCorners[k][1]];
            if (p > q) std::swap(p, q);
            if (q < 4) {
                t.child_edge[c][k] = kParentEdge;
                continue;
            }
            const auto it = std::lower_bound(edges.begin(), edges.end(), std::array<std::uint8_t, 2>{p, q});
            t.child_edge[c][k] = static_cast<std::uint8_t>(it - edges.begin());
        }
}

bool face_has_diagonal(unsigned mask, int face) {
    return std::popcount(mask & tet_face_edge_mask(face)) == 2;
}

std::vector<std::vector<LocalTet>> enumerate_tet_subdivisions(unsigned mask, unsigned diagonal_bits) {
    return SubdivisionSearch(mask, diagonal_bits).run();
}

GeneratedTetTemplates generate_tet_templates() {
    GeneratedTetTemplates g;
    for (auto& row : g.index)
        row.fill(kNoSuchCase);
    for (unsigned mask = 0; mask < 64; ++mask) {
        if (mask == 63) {
            const auto solutions = enumerate_tet_subdivisions(mask, 0);
            // Octahedron diagonals: midpoints of opposite edges (0,5) (1,4) (2,3).
            for (int d = 0; d < 3; ++d) {
                std::vector<std::vector<LocalTet>> with_d;
                for (const auto& s : solutions)
                    if (has_edge(s, 4 + d, 4 + 5 - d)) with_d.push_back(s);
                const auto* best = pick(with_d);
                g.index[mask][d] = best ? static_cast<std::int16_t>(g.templates.size()) : kUnrealisable;
                if (best) g.templates.push_back(make_template(*best));
            }
            continue;
        }
        for (unsigned bits = 0; bits < 16; ++bits) {
            bool valid = true;
            for (int f = 0; f < 4; ++f)
                if ((bits >> f & 1u) && !face_has_diagonal(mask, f)) valid = false;
            if (!valid) continue;
            const auto solutions = enumerate_tet_subdivisions(mask, bits);
            const auto* best = pick(solutions);
            g.index[mask][bits] = best ? static_cast<std::int16_t>(g.templates.size()) : kUnrealisable;
            if (best) g.templates.push_back(make_template(*best));
        }
    }
    return g;
}

std::string format_tet_templates(const GeneratedTetTemplates& g) {
    std::ostringstream o;
    o << "// Generated by tetstream-generate-templates (core/tools/generate_tet_templates.cpp)\n"
         "// from core/src/tet_template_generator.cpp. Do not edit: regenerate.\n"
         "// tests/core_tet_templates.cpp checks this file is the generator's output.\n"
         "// clang-format off\n"
         "#pragma once\n\n"
         "namespace tetstream {\n\n";
    o << "inline constexpr int kTetTemplateCount = " << g.templates.size() << ";\n\n";
    o << "inline constexpr TetSplitTemplate kTetTemplates[kTetTemplateCount] = {\n";
    for (const TetSplitTemplate& t : g.templates) {
        o << "  {" << int(t.child_count) << ", {{";
        for (int c = 0; c < t.child_count; ++c)
            o << (c ? "," : "") << "{" << int(t.children[c][0]) << "," << int(t.children[c][1]) << ","
              << int(t.children[c][2]) << "," << int(t.children[c][3]) << "}";
        o << "}},\n   " << int(t.new_edge_count) << ", {{";
        for (int e = 0; e < t.new_edge_count; ++e)
            o << (e ? "," : "") << "{" << int(t.new_edges[e][0]) << "," << int(t.new_edges[e][1]) << "}";
        o << "}},\n   {{";
        for (int c = 0; c < t.child_count; ++c) {
            o << (c ? "," : "") << "{";
            for (int k = 0; k < 6; ++k)
                o << (k ? "," : "") << int(t.child_edge[c][k]);
            o << "}";
        }
        o << "}}},\n";
    }
    o << "};\n\n";
    o << "inline constexpr std::int16_t kTetTemplateIndex[64][16] = {\n";
    for (unsigned mask = 0; mask < 64; ++mask) {
        o << "  {";
        for (int s = 0; s < 16; ++s)
            o << (s ? "," : "") << g.index[mask][s];
        o << "},\n";
    }
    o << "};\n\n}  // namespace tetstream\n";
    return o.str();
}

}  // namespace tetstream
