// tetstream — inner points: the face and volume criteria of Ruprecht &
// Müller (1998), §4 and Fig. 4, for what no edge sees ("a tetrahedron may
// contain a zero contour of the defining function which does not intersect
// its edges").
//
// At a leaf of the edge scheme (no edge splits), a face criterion that
// fires on one of its faces gives that face a point; the leaf becomes three
// pieces, the point joined to the opposite corner. A volume criterion that
// fires when no face does gives the leaf an inner point, joined to its four
// faces. Each piece is refined again by the edge scheme, and its leaves are
// tried again: a piece's face that fires is split in its turn (the paper's
// "apply the rule again to the sub-tetrahedra incident with other
// subdivided faces"). These are the only Steiner points tetstream makes,
// and only when asked.
//
// Conformity. The leaves of the edge scheme conform, so the leaf on the
// other side of a face has the same face. The face criterion must be a
// function of the face alone, computed from its corners in key order, and
// so must the point: its position is the centroid of the corners in key
// order, its key a tagged fold of their keys in that order
// (face_point_key), its level one more than the deepest corner's, its
// input faces the corners' common ones. Both leaves then split the face
// into the same three triangles with the same point, and refine them alike
// (their edges are decided by the edge criterion, as every edge is). An
// inner point is the leaf's own: no neighbour sees it.
//
// Contract: InnerPointRefiner::refine(corners, criterion, inner, sink)
// refines like TetRefiner::refine and sends the leaves to `sink`, after
// splitting each leaf that `inner` asks to. The pieces are refined by a
// second TetRefiner for each depth of nesting, made when first needed, so
// a leaf's pieces are refined where the leaf was, depth-first, and memory
// is that of one refiner a depth. No point is made past the level limit,
// which bounds the nesting: a face point past it is refused by the face's
// corners' levels, a fourth corner's would differ on the other side. The
// criterion's own limits (sizes) must make
// it stop firing as faces and pieces shrink: a face point does not shorten
// a face's longest edge, so a criterion should measure a face by its least
// altitude and a tetrahedron by its least height. Thread safety: one
// InnerPointRefiner per thread.
#pragma once

#include <algorithm>
#include <array>
#include <concepts>
#include <memory>
#include <vector>

#include "tetstream/core/refine.h"

namespace tetstream {

/// A face and volume criterion (Fig. 4). splits_face must give the same
/// answer for the three corners in any order (sort them by key).
template <class C>
concept InnerPointCriterion = requires(C& c, const Vertex& a, const Vertex& b, const Vertex& d, const Vertex& e) {
    { c.splits_face(a, b, d) } -> std::convertible_to<bool>;
    { c.splits_volume(a, b, d, e) } -> std::convertible_to<bool>;
};

namespace detail {

inline constexpr std::uint64_t kFacePointTag = 0x6a09e667f3bcc909ULL;
inline constexpr std::uint64_t kInnerPointTag = 0xbb67ae8584caa73bULL;

/// The corners in key order.
template <std::size_t N>
std::array<const Vertex*, N> by_key(std::array<const Vertex*, N> v) {
    std::sort(v.begin(), v.end(), [](const Vertex* a, const Vertex* b) { return a->key < b->key; });
    return v;
}

/// The point of the corners `v` (in key order): centroid, tagged key,
/// level, input faces, size (as make_midpoint's, over the shortest edge).
template <std::size_t N>
void make_centroid_point(const std::array<const Vertex*, N>& v, std::uint64_t tag, Vertex& out) {
    out = Vertex{};
    VertexKey key = v[0]->key;
    for (std::size_t i = 1; i < N; ++i)
        key = midpoint_key(key, v[i]->key);
    out.key = {key.hi ^ tag, key.lo};
    for (int k = 0; k < 3; ++k) {
        double sum = v[0]->position[k];
        for (std::size_t i = 1; i < N; ++i)
            sum += v[i]->position[k];
        out.position[k] = sum / double(N);
    }
    out.level = 0;
    out.input_faces = 0xFFFFu;
    std::int16_t size = kInputSizeExponent;
    for (std::size_t i = 0; i < N; ++i) {
        out.level = std::max(out.level, v[i]->level);
        out.input_faces &= v[i]->input_faces;
        size = std::min(size, v[i]->size_exponent);
        for (std::size_t j = i + 1; j < N; ++j)
            size = std::min(size, biased_exponent(squared_distance(v[i]->position, v[j]->position)));
    }
    ++out.level;
    out.size_exponent = static_cast<std::int16_t>(size - 2);
}

}  // namespace detail

/// The point of face (a, b, c), whichever order the corners come in.
inline void make_face_point(const Vertex& a, const Vertex& b, const Vertex& c, Vertex& out) {
    detail::make_centroid_point(detail::by_key<3>({&a, &b, &c}), detail::kFacePointTag, out);
}

/// The inner point of tetrahedron (a, b, c, d).
inline void make_inner_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, Vertex& out) {
    detail::make_centroid_point(detail::by_key<4>({&a, &b, &c, &d}), detail::kInnerPointTag, out);
}

/// How many leaves got a face point or an inner point.
struct InnerPointCounters {
    std::uint64_t face_points = 0;  ///< face splits made (each face twice: once from each side inside the mesh)
    std::uint64_t inner_points = 0;
};

class InnerPointRefiner {
public:
    explicit InnerPointRefiner(RefineLimits limits = {}) : limits_(limits) {}

    template <EdgeCriterion Criterion, InnerPointCriterion Inner, TetLeafSink Sink>
    void refine(const std::array<Vertex, 4>& corners, Criterion& criterion, Inner& inner, Sink& sink) {
        Leaves<Criterion, Inner, Sink> leaves{this, &criterion, &inner, &sink, 1};
        refiner(0).refine(corners, criterion, leaves);
    }
    /// An input of an indexed mesh whose vertices the caller has sampled.
    template <EdgeCriterion Criterion, InnerPointCriterion Inner, TetLeafSink Sink>
    void refine(const Vertex* vertices, const std::array<std::uint32_t, 4>& corner, Criterion& criterion, Inner& inner,
                Sink& sink, CornersSampled) {
        Leaves<Criterion, Inner, Sink> leaves{this, &criterion, &inner, &sink, 1};
        refiner(0).refine(vertices, corner, criterion, leaves, corners_sampled);
    }

    /// The edge scheme's counters, summed over the nested refiners.
    RefineCounters counters() const;
    const InnerPointCounters& inner_counters() const { return inner_counters_; }

private:
    /// The sink of the refiner at nesting `depth - 1`: a leaf that the
    /// inner criterion splits goes to the refiner at `depth`.
    template <class Criterion, class Inner, class Sink>
    struct Leaves {
        InnerPointRefiner* self;
        Criterion* criterion;
        Inner* inner;
        Sink* sink;
        std::size_t depth;
        void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
            if (!self->split(a, b, c, d, *criterion, *inner, *this)) (*sink)(a, b, c, d);
        }
    };

    TetRefiner& refiner(std::size_t depth) {
        while (nested_.size() <= depth)
            nested_.push_back(std::make_unique<TetRefiner>(limits_));
        return *nested_[depth];
    }

    /// Splits leaf (a, b, c, d) if a face or the volume asks to: true if it did.
    template <class Criterion, class Inner, class Leaves>
    bool split(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, Criterion& criterion, Inner& inner,
               const Leaves& leaves) {
        const std::array<const Vertex*, 4> v{&a, &b, &c, &d};
        for (int f = 0; f < 4; ++f) {
            const auto& k = kTetFaceCorners[f];
            // The level limit, like the criterion, is the face's alone: the
            // leaf on the other side has another fourth corner.
            if (std::max({v[k[0]]->level, v[k[1]]->level, v[k[2]]->level}) >= limits_.max_level) continue;
            if (!inner.splits_face(*v[k[0]], *v[k[1]], *v[k[2]])) continue;
            Vertex p;
            make_face_point(*v[k[0]], *v[k[1]], *v[k[2]], p);
            if constexpr (SamplingCriterion<Criterion>) criterion.sample(p);
            ++inner_counters_.face_points;
            Leaves next{leaves.self, leaves.criterion, leaves.inner, leaves.sink, leaves.depth + 1};
            for (int i = 0; i < 3; ++i)
                refiner(leaves.depth).refine_element({v[f], v[k[i]], v[k[(i + 1) % 3]], &p}, criterion, next);
            return true;
        }
        if (std::max({a.level, b.level, c.level, d.level}) >= limits_.max_level) return false;
        if (!inner.splits_volume(a, b, c, d)) return false;
        Vertex p;
        make_inner_point(a, b, c, d, p);
        if constexpr (SamplingCriterion<Criterion>) criterion.sample(p);
        ++inner_counters_.inner_points;
        Leaves next{leaves.self, leaves.criterion, leaves.inner, leaves.sink, leaves.depth + 1};
        for (int f = 0; f < 4; ++f) {
            const auto& k = kTetFaceCorners[f];
            refiner(leaves.depth).refine_element({&p, v[k[0]], v[k[1]], v[k[2]]}, criterion, next);
        }
        return true;
    }

    RefineLimits limits_;
    std::vector<std::unique_ptr<TetRefiner>> nested_;
    InnerPointCounters inner_counters_;
};

inline RefineCounters InnerPointRefiner::counters() const {
    RefineCounters sum;
    for (const auto& r : nested_)
        sum.merge(r->counters());
    return sum;
}

}  // namespace tetstream
