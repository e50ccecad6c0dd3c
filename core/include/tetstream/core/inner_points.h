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
// tried again: a face of the leaf that fires, and that a piece holds whole,
// is split in its turn (the paper's "apply the rule again to the
// sub-tetrahedra incident with other subdivided faces"). These are the only
// Steiner points tetstream makes, and only when asked.
//
// One round. Points are made only on faces, and in leaves, whose corners
// all descend from no Steiner point (kNoSteinerAncestor, a bit of the
// corners' input_faces: a function of the face alone). Those are the faces
// of the edge scheme's leaves, as the pieces never split them: their edges
// are decided as they were. The point lies past the level (below), so the
// edge rules see the feature from there on and refine it as they refine
// any crossing. A second round, on the pieces' own leaves, measured worse:
// it finds the faces that a crossing leaves cut, which belong to leaves
// the shape rule has already let flatten, and their pieces are flatter
// still (a worst radius ratio of 7e-8 against 1.5e-4, docs/algorithm.md).
//
// Conformity. The leaves of the edge scheme conform, so the leaf on the
// other side of a face has the same face. The face criterion must be a
// function of the face alone, and so must the point: the refiner hands
// the criterion the corners in key order, and the criterion places the
// point from them in that order (a grid criterion: at the sample of a
// lattice over the face that lies deepest past the level). The point's key
// is a tagged fold of the corners' keys in that order (make_face_point),
// its level one more than the deepest corner's, its input faces the
// corners' common ones. Both leaves then split the face into the same
// three triangles with the same point, and refine them alike (their edges
// are decided by the edge criterion, as every edge is). An inner point is
// the leaf's own: no neighbour sees it.
//
// Why the point goes where the feature is, not at the centroid: a point
// past the level makes its edges to the corners cross it, so the edge
// rules see the feature from then on. A centroid that misses it leaves it
// inside thinner pieces, split again and again.
//
// Contract: InnerPointRefiner::refine(corners, criterion, inner, sink)
// refines like TetRefiner::refine and sends the leaves to `sink`, after
// splitting each leaf that `inner` asks to. The pieces are refined by a
// second TetRefiner for each depth of nesting, made when first needed, so
// a leaf's pieces are refined where the leaf was, depth-first, and memory
// is that of one refiner a depth. A leaf's four faces and its volume are
// each split at most once, so the nesting is at most five deep. No point
// is made past the level limit: a face point past it is refused by the
// face's corners' levels, as a fourth corner's would differ on the other
// side. Thread safety: one InnerPointRefiner per thread.
#pragma once

#include <algorithm>
#include <array>
#include <concepts>
#include <memory>
#include <vector>

#include "tetstream/core/refine.h"

namespace tetstream {

/// A face and volume criterion (Fig. 4). The refiner passes the corners in
/// key order. A test that fires writes the point's position to `at`: it
/// must lie strictly inside the face or the tetrahedron, and be a function
/// of the corners in the order given, computed bit for bit alike wherever
/// the face is met.
template <class C>
concept InnerPointCriterion = requires(C& c, const Vertex& a, const Vertex& b, const Vertex& d, const Vertex& e,
                                       Vec3& at) {
    { c.face_point(a, b, d, at) } -> std::convertible_to<bool>;
    { c.inner_point(a, b, d, e, at) } -> std::convertible_to<bool>;
};

/// A face and volume criterion behind one virtual call a test, for callers
/// that choose it at run time (the stream layer's workers: one copy a
/// thread, made by a factory). The calls come once a face of each leaf, not
/// in the edge scheme's loop. Adapted to InnerPointCriterion by
/// InnerPointTestRef.
class InnerPointTest {
public:
    virtual ~InnerPointTest() = default;
    virtual bool face_point(const Vertex& a, const Vertex& b, const Vertex& c, Vec3& at) = 0;
    virtual bool inner_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, Vec3& at) = 0;
    /// Samples of whatever the test reads, for a report; 0 if it counts none.
    virtual std::uint64_t samples() const { return 0; }
};

struct InnerPointTestRef {
    InnerPointTest* test;
    bool face_point(const Vertex& a, const Vertex& b, const Vertex& c, Vec3& at) {
        return test->face_point(a, b, c, at);
    }
    bool inner_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, Vec3& at) {
        return test->inner_point(a, b, c, d, at);
    }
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

/// The barycentric coordinates of `at` in the triangle (N = 3, `at` taken
/// in its plane) or tetrahedron (N = 4) of the corners `v`: ratios of the
/// areas or volumes `at` makes with each face to the whole's.
template <std::size_t N>
std::array<double, N> barycentric(const std::array<const Vertex*, N>& v, const Vec3& at) {
    std::array<double, N> w{};
    if constexpr (N == 3) {
        const Vec3 normal = cross(sub(v[1]->position, v[0]->position), sub(v[2]->position, v[0]->position));
        const double whole = dot(normal, normal);
        for (std::size_t i = 0; i < 3; ++i) {
            const Vec3& p = v[(i + 1) % 3]->position;
            const Vec3& q = v[(i + 2) % 3]->position;
            w[i] = dot(cross(sub(p, at), sub(q, at)), normal) / whole;
        }
    } else {
        const double whole = orient3d(v[0]->position, v[1]->position, v[2]->position, v[3]->position);
        for (std::size_t i = 0; i < 4; ++i) {
            std::array<Vec3, 4> p{v[0]->position, v[1]->position, v[2]->position, v[3]->position};
            p[i] = at;
            w[i] = orient3d(p[0], p[1], p[2], p[3]) / whole;
        }
    }
    return w;
}

/// The point at `at` of the corners `v` (in key order): tagged key, level,
/// input faces, size (as make_midpoint's, over the shortest edge), and
/// attributes interpolated at `at`.
template <std::size_t N>
void make_steiner_point(const std::array<const Vertex*, N>& v, std::uint64_t tag, const Vec3& at, Vertex& out) {
    out = Vertex{};
    VertexKey key = v[0]->key;
    for (std::size_t i = 1; i < N; ++i)
        key = midpoint_key(key, v[i]->key);
    out.key = {key.hi ^ tag, key.lo};
    out.position = at;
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
    out.input_faces &= static_cast<std::uint16_t>(~kNoSteinerAncestor);
    out.size_exponent = static_cast<std::int16_t>(size - 2);
    // Attributes by barycentric interpolation at `at` (as make_midpoint's,
    // linear, and a function of the corners in key order and `at` alone).
    const std::array<double, N> w = barycentric(v, at);
    for (std::size_t a = 0; a < kMaxVertexAttributes; ++a) {
        double value = 0;
        for (std::size_t i = 0; i < N; ++i)
            value += w[i] * v[i]->attributes[a];
        out.attributes[a] = value;
    }
}

}  // namespace detail

/// The point at `at` of face (a, b, c), whichever order the corners come in
/// (its key, level, faces and size are the face's).
inline void make_face_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vec3& at, Vertex& out) {
    detail::make_steiner_point(detail::by_key<3>({&a, &b, &c}), detail::kFacePointTag, at, out);
}

/// The inner point at `at` of tetrahedron (a, b, c, d).
inline void make_inner_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, const Vec3& at,
                             Vertex& out) {
    detail::make_steiner_point(detail::by_key<4>({&a, &b, &c, &d}), detail::kInnerPointTag, at, out);
}

/// Calls `f(x, w)` for each point x of the lattice of step 1/n strictly
/// inside the simplex of the N corners `v` (a face, N = 3, or a
/// tetrahedron, 4; n >= N), in a fixed order: x = sum of (w_i / n) v_i over
/// the corners in the order given, every w_i >= 1, and w the least w_i
/// (how far x is from the simplex's faces, in lattice steps). So a caller
/// that passes the corners in key order gets the same points, bit for bit,
/// wherever it meets them.
template <std::size_t N, class F>
void for_each_inner_lattice_point(const std::array<const Vertex*, N>& v, int n, F&& f) {
    static_assert(N == 3 || N == 4);
    std::array<int, N> w{};
    const auto visit = [&] {
        Vec3 x = scale(v[0]->position, double(w[0]) / double(n));
        for (std::size_t i = 1; i < N; ++i)
            x = add(x, scale(v[i]->position, double(w[i]) / double(n)));
        f(x, *std::min_element(w.begin(), w.end()));
    };
    for (w[0] = 1; w[0] <= n - int(N) + 1; ++w[0])
        for (w[1] = 1; w[0] + w[1] <= n - int(N) + 2; ++w[1]) {
            if constexpr (N == 3) {
                w[2] = n - w[0] - w[1];
                visit();
            } else {
                for (w[2] = 1; w[0] + w[1] + w[2] <= n - 1; ++w[2]) {
                    w[3] = n - w[0] - w[1] - w[2];
                    visit();
                }
            }
        }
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
        Leaves next{leaves.self, leaves.criterion, leaves.inner, leaves.sink, leaves.depth + 1};
        for (int f = 0; f < 4; ++f) {
            const auto& k = kTetFaceCorners[f];
            // The level limit, like the criterion, is the face's alone: the
            // leaf on the other side has another fourth corner.
            if (std::max({v[k[0]]->level, v[k[1]]->level, v[k[2]]->level}) >= limits_.max_level) continue;
            if (!(v[k[0]]->input_faces & v[k[1]]->input_faces & v[k[2]]->input_faces & kNoSteinerAncestor)) continue;
            const auto face = detail::by_key<3>({v[k[0]], v[k[1]], v[k[2]]});
            Vec3 at;
            if (!inner.face_point(*face[0], *face[1], *face[2], at)) continue;
            Vertex p;
            detail::make_steiner_point(face, detail::kFacePointTag, at, p);
            if constexpr (SamplingCriterion<Criterion>) criterion.sample(p);
            ++inner_counters_.face_points;
            for (int i = 0; i < 3; ++i)
                refiner(leaves.depth).refine_element({v[f], v[k[i]], v[k[(i + 1) % 3]], &p}, criterion, next);
            return true;
        }
        if (std::max({a.level, b.level, c.level, d.level}) >= limits_.max_level) return false;
        if (!(a.input_faces & b.input_faces & c.input_faces & d.input_faces & kNoSteinerAncestor)) return false;
        const auto tet = detail::by_key<4>(v);
        Vec3 at;
        if (!inner.inner_point(*tet[0], *tet[1], *tet[2], *tet[3], at)) return false;
        Vertex p;
        detail::make_steiner_point(tet, detail::kInnerPointTag, at, p);
        if constexpr (SamplingCriterion<Criterion>) criterion.sample(p);
        ++inner_counters_.inner_points;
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
    // A leaf that got a point was counted as a leaf by the refiner that
    // made it; its pieces' leaves are counted by the next.
    sum.leaves -= inner_counters_.face_points + inner_counters_.inner_points;
    return sum;
}

}  // namespace tetstream
