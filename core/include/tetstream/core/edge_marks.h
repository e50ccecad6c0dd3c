// tetstream — derived edge marks: the paper's tetrahedron-level criteria
// (Ruprecht & Müller 1998, §4) kept to the edge-only scheme.
//
// §4 proposes to handle a criterion that is not a function of an edge in
// breadth-first mode: a tetrahedron that the criterion flags marks its
// edges for splitting, and its neighbours see the marks through the shared
// edge table. Across work units, shards and nodes there is no shared table,
// and a mark that one side sees and the other does not is a crack. So the
// marks here are a set over the whole job, made before its leaves are
// written, in rounds over the whole input:
//
//     M = {}
//     repeat: refine with "the criterion, or the edge is in M";
//             test every leaf; M' = M + the edges of each leaf that fires
//     until M' == M
//
// then refine once more with M, writing. An edge splits iff the engine's
// rules allow it and (the criterion says so or the edge is in M): a
// function of the edge and of a set that every process computes alike, so
// the leaves conform across any partition of the work and do not depend on
// thread count or order. M grows at each round and is bounded by the edges
// that refinement under the level limit can make, so the rounds end.
//
// This file holds the set (EdgeMarks), its key (MarkedEdge, from the edge's
// endpoint keys in the strict order), and the marking of a leaf by a face
// and volume test (mark_leaf: a face that fires marks its three edges, a
// leaf whose volume fires when no face does marks its six). The rounds are
// the refine job's (stream/refine_job.h). Thread safety: an EdgeMarks is
// read-only once made, and shared by every thread.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <iterator>
#include <vector>

#include "tetstream/core/inner_points.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

/// An edge by its endpoint keys, the lesser first.
struct MarkedEdge {
    VertexKey lo, hi;
    friend bool operator==(const MarkedEdge&, const MarkedEdge&) = default;
    friend bool operator<(const MarkedEdge& a, const MarkedEdge& b) {
        return a.lo < b.lo || (a.lo == b.lo && a.hi < b.hi);
    }
};

inline MarkedEdge marked_edge(const Vertex& a, const Vertex& b) {
    const CanonicalEdge e = canonical_edge(a, b);
    return {e.lo->key, e.hi->key};
}

/// A set of marked edges: sorted, each once.
class EdgeMarks {
public:
    bool empty() const { return edges_.empty(); }
    std::size_t size() const { return edges_.size(); }
    bool contains(const Vertex& a, const Vertex& b) const {
        return std::binary_search(edges_.begin(), edges_.end(), marked_edge(a, b));
    }
    /// Adds `more` (any order, repeats allowed); returns how many were new.
    std::size_t add(std::vector<MarkedEdge> more) {
        std::sort(more.begin(), more.end());
        more.erase(std::unique(more.begin(), more.end()), more.end());
        std::vector<MarkedEdge> merged;
        merged.reserve(edges_.size() + more.size());
        std::set_union(edges_.begin(), edges_.end(), more.begin(), more.end(), std::back_inserter(merged));
        const std::size_t added = merged.size() - edges_.size();
        edges_ = std::move(merged);
        return added;
    }
    const std::vector<MarkedEdge>& edges() const { return edges_; }

private:
    std::vector<MarkedEdge> edges_;
};

/// Tests leaf (a, b, c, d) with `test`'s face and volume tests, corners in
/// key order as InnerPointCriterion asks (the points they would place are
/// not used), and appends the edges to mark: a face's three edges for each
/// face that fires, else all six if the volume does. Returns whether any.
template <InnerPointCriterion Test>
bool mark_leaf(Test& test, const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d,
               std::vector<MarkedEdge>& out) {
    const std::array<const Vertex*, 4> v{&a, &b, &c, &d};
    bool any = false;
    Vec3 at;
    for (int f = 0; f < 4; ++f) {
        const auto& k = kTetFaceCorners[f];
        const auto face = detail::by_key<3>({v[k[0]], v[k[1]], v[k[2]]});
        if (!test.face_point(*face[0], *face[1], *face[2], at)) continue;
        out.push_back(marked_edge(*face[0], *face[1]));
        out.push_back(marked_edge(*face[1], *face[2]));
        out.push_back(marked_edge(*face[0], *face[2]));
        any = true;
    }
    if (any) return true;
    const auto tet = detail::by_key<4>(v);
    if (!test.inner_point(*tet[0], *tet[1], *tet[2], *tet[3], at)) return false;
    for (const auto& e : kTetEdgeCorners)
        out.push_back(marked_edge(*v[e[0]], *v[e[1]]));
    return true;
}

}  // namespace tetstream
