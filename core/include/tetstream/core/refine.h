// tetstream — depth-first refinement of one tetrahedron (or triangle).
//
// Implements the edge-based adaptive subdivision of Ruprecht & Müller, "A
// Scheme for Edge-based Adaptive Tetrahedron Subdivision" (1998): a
// tetrahedron whose edges the criterion splits is replaced by the template
// for its split pattern, and the children are refined in turn until no edge
// splits. Every decision is a function of one edge and every face is
// triangulated from its own edges, so a mesh refined one tetrahedron at a
// time, in any order, on any number of machines, is conforming.
//
// Memory: an explicit stack of fixed capacity, allocated once per refiner.
// Vertices live in a pool used in stack order: a frame remembers the pool
// height its vertices need, and popping it releases everything above.
//
// Depth bound (docs/algorithm.md, tested): every child of a split has a
// larger sum of vertex levels than its parent, and a tetrahedron can split
// only while two of its corners are below the maximum level L, so a chain of
// splits from an input tetrahedron is at most 4L - 1 long. The stack then
// never holds more than 1 + 7 (4L - 1) frames, the pool never more than
// 4 + 6 (4L - 1) vertices, and the capacity is computed from L: it cannot
// overflow. The same holds for triangles with 3L - 1.
//
// Split decisions are made once per edge per split: the parent's unsplit
// edges are known to be unsplit in the children, and each edge a template
// creates is decided once for all children that share it.
//
// Thread safety: a refiner owns mutable buffers; use one per thread.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "tetstream/core/criterion.h"
#include "tetstream/core/edge_order.h"
#include "tetstream/core/tet_templates.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/triangle_templates.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

/// Thrown for inputs the engine cannot refine (inverted or degenerate
/// element, limits out of range).
class RefineError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Largest accepted maximum level (keeps pool indices in 16 bits).
inline constexpr std::uint32_t kLevelCeiling = 2048;

/// How configuration 6 cuts its inner octahedron.
enum class OctahedronDiagonal : std::uint8_t {
    shortest,  ///< the shortest of the three diagonals (strict edge order): bounded quality
    first,     ///< always the diagonal between the midpoints of edges 0 and 5 (for studies)
};

struct RefineLimits {
    /// An edge (a, b) is split only if max(level a, level b) < max_level, so
    /// no vertex beyond max_level is created. An edge rule, so it keeps
    /// conformity; it also bounds the stack.
    std::uint32_t max_level = 30;
    OctahedronDiagonal octahedron_diagonal = OctahedronDiagonal::shortest;
    /// log2 of the number of entries of the edge decision cache (0: none).
    /// The cache remembers decisions of recently seen edges, across input
    /// elements, so an edge shared by neighbouring (sub)tetrahedra is decided
    /// once instead of once per tetrahedron. Valid because a decision is a
    /// function of the edge alone; 16 bytes an entry.
    std::uint32_t edge_cache_bits = 12;
};

/// What a refiner did, summed over calls until reset.
struct RefineCounters {
    std::uint64_t inputs = 0;       ///< elements refined
    std::uint64_t leaves = 0;       ///< elements sent to the sink
    std::uint64_t splits = 0;       ///< interior nodes of the refinement trees
    std::uint64_t evaluations = 0;  ///< criterion calls
    std::uint64_t cache_hits = 0;   ///< decisions answered by the edge cache
    std::uint32_t max_depth = 0;    ///< longest chain of splits below an input
    std::uint32_t max_stack = 0;    ///< most frames on the stack at once
    std::uint32_t max_pool = 0;     ///< most vertices in the pool at once

    void merge(const RefineCounters& o) {
        inputs += o.inputs;
        leaves += o.leaves;
        splits += o.splits;
        evaluations += o.evaluations;
        cache_hits += o.cache_hits;
        max_depth = std::max(max_depth, o.max_depth);
        max_stack = std::max(max_stack, o.max_stack);
        max_pool = std::max(max_pool, o.max_pool);
    }
};

/// Longest chain of splits below one tetrahedron when no vertex may exceed
/// `max_level`.
constexpr std::uint32_t tet_depth_bound(std::uint32_t max_level) {
    return max_level == 0 ? 0 : 4 * max_level - 1;
}
constexpr std::uint32_t tet_stack_capacity(std::uint32_t max_level) {
    return 1 + 7 * tet_depth_bound(max_level);
}
constexpr std::uint32_t tet_pool_capacity(std::uint32_t max_level) {
    return 4 + 6 * tet_depth_bound(max_level);
}
constexpr std::uint32_t tri_depth_bound(std::uint32_t max_level) {
    return max_level == 0 ? 0 : 3 * max_level - 1;
}
constexpr std::uint32_t tri_stack_capacity(std::uint32_t max_level) {
    return 1 + 3 * tri_depth_bound(max_level);
}
constexpr std::uint32_t tri_pool_capacity(std::uint32_t max_level) {
    return 3 + 3 * tri_depth_bound(max_level);
}

namespace detail {

/// For each split mask, the faces with exactly two split edges and those two
/// edges in kTetFaceEdges order: the faces whose diagonal the order decides.
struct MaskFaces {
    std::uint8_t count = 0;
    std::array<std::array<std::uint8_t, 3>, 4> face_first_second{};
};

constexpr std::array<MaskFaces, 64> make_mask_faces() {
    std::array<MaskFaces, 64> table{};
    for (unsigned mask = 0; mask < 64; ++mask)
        for (std::uint8_t f = 0; f < 4; ++f) {
            std::uint8_t split[3] = {0, 0, 0};
            int n = 0;
            for (int k = 0; k < 3; ++k)
                if (mask >> kTetFaceEdges[f][k] & 1u) split[n++] = kTetFaceEdges[f][k];
            if (n == 2) table[mask].face_first_second[table[mask].count++] = {f, split[0], split[1]};
        }
    return table;
}

inline constexpr auto kMaskFaces = make_mask_faces();

/// Strict "edge (a, b) is shorter than edge (c, d)", computing keys only on a
/// length tie.
inline bool edge_shorter(double ab2, const Vertex& a, const Vertex& b, double cd2, const Vertex& c, const Vertex& d) {
    if (ab2 != cd2) return ab2 < cd2;
    return shorter(edge_rank(a, b), edge_rank(c, d));
}

struct TetFrame {
    std::array<std::uint16_t, 4> v;  ///< pool indices
    std::uint16_t pool_mark;         ///< pool height this frame's vertices need
    std::uint8_t mask;               ///< decided split pattern
    std::uint8_t unused = 0;
    std::uint32_t depth;
};

struct TriFrame {
    std::array<std::uint16_t, 3> v;
    std::uint16_t pool_mark;
    std::uint8_t mask;
    std::uint8_t unused = 0;
    std::uint16_t unused2 = 0;
    std::uint32_t depth;
};

/// Direct-mapped cache of split decisions keyed by edge. The tag is a
/// symmetric function of the endpoint keys (xor of the low words, sum of the
/// high words with the decision in its lowest bit), so no sorting is needed;
/// two distinct edges share a tag with probability about 2^-127, the order of
/// a key collision. An empty slot holds t0 = 0, t1 = all ones, which a real
/// edge matches only if its keys' low words are equal and their high words
/// sum to all ones (or one less): the same 2^-127.
class EdgeDecisionCache {
public:
    struct Entry {
        std::uint64_t t0, t1;
    };
    explicit EdgeDecisionCache(std::uint32_t bits)
        : mask_(bits ? (std::uint64_t(1) << bits) - 1 : 0), entries_(bits ? new Entry[mask_ + 1] : nullptr) {
        for (std::uint64_t i = 0; bits && i <= mask_; ++i)
            entries_[i] = {0, ~std::uint64_t(0)};
    }
    Entry* entries() const { return entries_.get(); }
    std::uint64_t mask() const { return mask_; }

private:
    std::uint64_t mask_;
    std::unique_ptr<Entry[]> entries_;
};

/// Split decisions for one refine() call: the level rule, the cache, the
/// criterion, with the counters in locals (the compiler cannot keep members
/// in registers across stores into vertices, which are also 64-bit words).
template <class Criterion>
struct EdgeDecider {
    Criterion& criterion;
    std::uint32_t max_level;
    EdgeDecisionCache::Entry* cache;
    std::uint64_t cache_mask;
    std::uint64_t evaluations = 0;
    std::uint64_t cache_hits = 0;

    bool evaluate(const Vertex& a, const Vertex& b) {
        ++evaluations;
        const bool a_first = a.key < b.key;
        return static_cast<bool>(criterion(a_first ? a : b, a_first ? b : a));
    }

    bool operator()(const Vertex& a, const Vertex& b) {
        if ((a.level > b.level ? a.level : b.level) >= max_level) return false;
        if (!cache) return evaluate(a, b);
        const std::uint64_t t0 = a.key.lo ^ b.key.lo;
        const std::uint64_t t1 = (a.key.hi + b.key.hi) & ~std::uint64_t(1);
        EdgeDecisionCache::Entry& e = cache[(t0 ^ (t0 >> 29)) & cache_mask];
        if (e.t0 == t0 && (e.t1 & ~std::uint64_t(1)) == t1) {
            ++cache_hits;
            return e.t1 & 1u;
        }
        const bool split = evaluate(a, b);
        e = {t0, t1 | std::uint64_t(split)};
        return split;
    }
};

inline void check_limits(const RefineLimits& limits) {
    if (limits.edge_cache_bits > 24)
        throw RefineError("edge_cache_bits " + std::to_string(limits.edge_cache_bits) + " exceeds 24");
    if (limits.max_level > kLevelCeiling)
        throw RefineError("max_level " + std::to_string(limits.max_level) + " exceeds the ceiling " +
                          std::to_string(kLevelCeiling));
}

}  // namespace detail

namespace detail {

/// What both refiners own: limits, the fixed-capacity stack and vertex pool,
/// the decision cache and the counters. Capacities come from the depth bound.
template <class Frame>
class RefinerState {
public:
    const RefineCounters& counters() const { return counters_; }
    void reset_counters() { counters_ = {}; }
    const RefineLimits& limits() const { return limits_; }
    std::uint32_t stack_capacity() const { return stack_capacity_; }
    std::uint32_t pool_capacity() const { return pool_capacity_; }

protected:
    RefinerState(RefineLimits limits, std::uint32_t stack_capacity, std::uint32_t pool_capacity)
        : limits_((check_limits(limits), limits)),
          stack_capacity_(stack_capacity),
          pool_capacity_(pool_capacity),
          stack_(new Frame[stack_capacity]),
          pool_(new Vertex[pool_capacity]),
          cache_(limits.edge_cache_bits) {}

    RefineLimits limits_;
    std::uint32_t stack_capacity_;
    std::uint32_t pool_capacity_;
    std::unique_ptr<Frame[]> stack_;
    std::unique_ptr<Vertex[]> pool_;
    EdgeDecisionCache cache_;
    RefineCounters counters_;
};

}  // namespace detail

/// Refines tetrahedra depth-first. Reuse one object for many inputs: its
/// buffers are allocated once, in the constructor.
class TetRefiner : public detail::RefinerState<detail::TetFrame> {
public:
    explicit TetRefiner(RefineLimits limits = {})
        : RefinerState(limits, tet_stack_capacity(limits.max_level), tet_pool_capacity(limits.max_level)) {}

    /// Refines the positive tetrahedron (c0, c1, c2, c3) to its leaves and
    /// sends each to `sink`. Corner positions, keys and levels are taken as
    /// given; input_faces is set here (corner i lies on all faces but i) and,
    /// for a sampling criterion, attributes are sampled here.
    /// Throws RefineError if the tetrahedron is not positively oriented.
    template <EdgeCriterion Criterion, TetLeafSink Sink>
    void refine(const std::array<Vertex, 4>& corners, Criterion& criterion, Sink& sink);
};

/// Refines triangles depth-first by the triangle rule (paper §2); the same
/// design as TetRefiner. Input triangles must be non-degenerate.
class TriRefiner : public detail::RefinerState<detail::TriFrame> {
public:
    explicit TriRefiner(RefineLimits limits = {})
        : RefinerState(limits, tri_stack_capacity(limits.max_level), tri_pool_capacity(limits.max_level)) {}

    /// input_faces of corner i gets the bits of the triangle edges through it.
    template <EdgeCriterion Criterion, TriLeafSink Sink>
    void refine(const std::array<Vertex, 3>& corners, Criterion& criterion, Sink& sink);
};

// ---------------------------------------------------------------------------

template <EdgeCriterion Criterion, TetLeafSink Sink>
void TetRefiner::refine(const std::array<Vertex, 4>& corners, Criterion& criterion, Sink& sink) {
    Vertex* const pool = pool_.get();
    detail::TetFrame* const stack = stack_.get();
    for (int i = 0; i < 4; ++i) {
        pool[i] = corners[i];
        pool[i].input_faces = 0xFu & ~(1u << i);
        if constexpr (SamplingCriterion<Criterion>) criterion.sample(pool[i]);
    }
    if (!(orient3d(pool[0].position, pool[1].position, pool[2].position, pool[3].position) > 0.0))
        throw RefineError("tetrahedron is inverted or degenerate (orientation <= 0)");
    detail::EdgeDecider<Criterion> decide{criterion, limits_.max_level, cache_.entries(), cache_.mask()};
    std::uint64_t leaves = 0, splits = 0;

    std::uint8_t root_mask = 0;
    for (int e = 0; e < 6; ++e)
        if (decide(pool[kTetEdgeCorners[e][0]], pool[kTetEdgeCorners[e][1]])) root_mask |= 1u << e;
    stack[0] = {{0, 1, 2, 3}, 4, root_mask, 0, 0};
    std::uint32_t sp = 1;
    std::uint32_t max_stack = 1, max_pool = 4, max_depth = 0;

    while (sp != 0) {
        const detail::TetFrame frame = stack[--sp];
        if (frame.mask == 0) {
            sink(pool[frame.v[0]], pool[frame.v[1]], pool[frame.v[2]], pool[frame.v[3]]);
            ++leaves;
            continue;
        }
        ++splits;
        // Local points: corners, then the midpoints of split edges.
        std::array<std::uint16_t, 10> point{frame.v[0], frame.v[1], frame.v[2], frame.v[3], 0, 0, 0, 0, 0, 0};
        std::array<double, 6> length2{};
        std::uint32_t top = frame.pool_mark;
        if (top + 6 > pool_capacity_)  // excluded by the depth bound
            throw RefineError("refinement vertex pool capacity " + std::to_string(pool_capacity_) + " exceeded");
        for (int e = 0; e < 6; ++e) {
            if (!(frame.mask >> e & 1u)) continue;
            const Vertex& a = pool[frame.v[kTetEdgeCorners[e][0]]];
            const Vertex& b = pool[frame.v[kTetEdgeCorners[e][1]]];
            length2[e] = squared_length(a, b);
            Vertex& m = pool[top];
            make_midpoint(a, b, m);
            if constexpr (SamplingCriterion<Criterion>) criterion.sample(m);
            point[4 + e] = static_cast<std::uint16_t>(top++);
        }
        unsigned slot = 0;
        if (frame.mask == 63) {
            if (limits_.octahedron_diagonal == OctahedronDiagonal::shortest) {
                double best2 = squared_length(pool[point[4]], pool[point[9]]);
                for (unsigned d = 1; d < 3; ++d) {
                    const Vertex& p = pool[point[4 + d]];
                    const Vertex& q = pool[point[9 - d]];
                    const double d2 = squared_length(p, q);
                    if (detail::edge_shorter(d2, p, q, best2, pool[point[4 + slot]], pool[point[9 - slot]])) {
                        slot = d;
                        best2 = d2;
                    }
                }
            }
        } else {
            const detail::MaskFaces& faces = detail::kMaskFaces[frame.mask];
            for (int i = 0; i < faces.count; ++i) {
                const auto& fs = faces.face_first_second[i];
                const int e1 = fs[1], e2 = fs[2];
                // Bit set when the second edge is the longer one.
                if (detail::edge_shorter(length2[e1], pool[frame.v[kTetEdgeCorners[e1][0]]],
                                         pool[frame.v[kTetEdgeCorners[e1][1]]], length2[e2],
                                         pool[frame.v[kTetEdgeCorners[e2][0]]], pool[frame.v[kTetEdgeCorners[e2][1]]]))
                    slot |= 1u << fs[0];
            }
        }
        const std::int16_t index = kTetTemplateIndex[frame.mask][slot];
        if (index < 0)  // impossible under a strict order; kept as an invariant check
            throw RefineError("no subdivision template for split mask " + std::to_string(frame.mask) + " slot " +
                              std::to_string(slot));
        const TetSplitTemplate& t = kTetTemplates[index];

        std::uint32_t decided = 0;  // bit i: new edge i splits; bit kParentEdge stays 0
        for (int i = 0; i < t.new_edge_count; ++i)
            if (decide(pool[point[t.new_edges[i][0]]], pool[point[t.new_edges[i][1]]])) decided |= 1u << i;

        if (sp + t.child_count > stack_capacity_)  // excluded by the depth bound
            throw RefineError("refinement stack capacity " + std::to_string(stack_capacity_) + " exceeded");
        const std::uint32_t depth = frame.depth + 1;
        for (int c = t.child_count - 1; c >= 0; --c) {
            detail::TetFrame& child = stack[sp++];
            for (int k = 0; k < 4; ++k)
                child.v[k] = point[t.children[c][k]];
            std::uint8_t mask = 0;
            for (int k = 0; k < 6; ++k)
                mask |= static_cast<std::uint8_t>((decided >> t.child_edge[c][k] & 1u) << k);
            child.mask = mask;
            child.pool_mark = static_cast<std::uint16_t>(top);
            child.depth = depth;
        }
        max_stack = std::max(max_stack, sp);
        max_pool = std::max(max_pool, top);
        max_depth = std::max(max_depth, depth);
    }
    counters_.merge({1, leaves, splits, decide.evaluations, decide.cache_hits, max_depth, max_stack, max_pool});
}

template <EdgeCriterion Criterion, TriLeafSink Sink>
void TriRefiner::refine(const std::array<Vertex, 3>& corners, Criterion& criterion, Sink& sink) {
    Vertex* const pool = pool_.get();
    detail::TriFrame* const stack = stack_.get();
    for (int i = 0; i < 3; ++i) {
        pool[i] = corners[i];
        pool[i].input_faces = 0;
        for (int e = 0; e < 3; ++e)
            if (kTriEdgeCorners[e][0] == i || kTriEdgeCorners[e][1] == i) pool[i].input_faces |= 1u << e;
        if constexpr (SamplingCriterion<Criterion>) criterion.sample(pool[i]);
    }
    if (!(triangle_area(pool[0].position, pool[1].position, pool[2].position) > 0.0))
        throw RefineError("triangle is degenerate (zero area)");
    detail::EdgeDecider<Criterion> decide{criterion, limits_.max_level, cache_.entries(), cache_.mask()};
    std::uint64_t leaves = 0, splits = 0;

    std::uint8_t root_mask = 0;
    for (int e = 0; e < 3; ++e)
        if (decide(pool[kTriEdgeCorners[e][0]], pool[kTriEdgeCorners[e][1]])) root_mask |= 1u << e;
    stack[0] = {{0, 1, 2}, 3, root_mask, 0, 0, 0};
    std::uint32_t sp = 1;
    std::uint32_t max_stack = 1, max_pool = 3, max_depth = 0;

    while (sp != 0) {
        const detail::TriFrame frame = stack[--sp];
        if (frame.mask == 0) {
            sink(pool[frame.v[0]], pool[frame.v[1]], pool[frame.v[2]]);
            ++leaves;
            continue;
        }
        ++splits;
        std::array<std::uint16_t, 6> point{frame.v[0], frame.v[1], frame.v[2], 0, 0, 0};
        std::array<double, 3> length2{};
        std::uint32_t top = frame.pool_mark;
        if (top + 3 > pool_capacity_)
            throw RefineError("refinement vertex pool capacity " + std::to_string(pool_capacity_) + " exceeded");
        int first = -1, second = -1;
        for (int e = 0; e < 3; ++e) {
            if (!(frame.mask >> e & 1u)) continue;
            (first < 0 ? first : second) = e;
            const Vertex& a = pool[frame.v[kTriEdgeCorners[e][0]]];
            const Vertex& b = pool[frame.v[kTriEdgeCorners[e][1]]];
            length2[e] = squared_length(a, b);
            Vertex& m = pool[top];
            make_midpoint(a, b, m);
            if constexpr (SamplingCriterion<Criterion>) criterion.sample(m);
            point[3 + e] = static_cast<std::uint16_t>(top++);
        }
        int longer = 0;
        if (std::popcount(static_cast<unsigned>(frame.mask)) == 2) {
            const bool second_longer = detail::edge_shorter(
                length2[first], pool[frame.v[kTriEdgeCorners[first][0]]], pool[frame.v[kTriEdgeCorners[first][1]]],
                length2[second], pool[frame.v[kTriEdgeCorners[second][0]]], pool[frame.v[kTriEdgeCorners[second][1]]]);
            longer = second_longer ? second : first;
        }
        const TriSplitPlan& plan = kTriPlans[frame.mask][longer];
        std::uint32_t decided = 0;
        for (int i = 0; i < plan.new_edge_count; ++i)
            if (decide(pool[point[plan.new_edges[i][0]]], pool[point[plan.new_edges[i][1]]])) decided |= 1u << i;
        if (sp + plan.split.child_count > stack_capacity_)
            throw RefineError("refinement stack capacity " + std::to_string(stack_capacity_) + " exceeded");
        const std::uint32_t depth = frame.depth + 1;
        for (int c = plan.split.child_count - 1; c >= 0; --c) {
            detail::TriFrame& child = stack[sp++];
            for (int k = 0; k < 3; ++k)
                child.v[k] = point[plan.split.children[c][k]];
            std::uint8_t mask = 0;
            for (int k = 0; k < 3; ++k)
                mask |= static_cast<std::uint8_t>((decided >> plan.child_edge[c][k] & 1u) << k);
            child.mask = mask;
            child.pool_mark = static_cast<std::uint16_t>(top);
            child.depth = depth;
        }
        max_stack = std::max(max_stack, sp);
        max_pool = std::max(max_pool, top);
        max_depth = std::max(max_depth, depth);
    }
    counters_.merge({1, leaves, splits, decide.evaluations, decide.cache_hits, max_depth, max_stack, max_pool});
}

}  // namespace tetstream
