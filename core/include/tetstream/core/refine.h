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
// Vertices live in a pool used in stack order. A split creates the
// midpoints of the new edges it decides to split, once, for all the children
// that share them; a frame remembers the pool height its vertices need, and
// popping it releases everything above. Leaves go to the sink as soon as
// they are made and never touch the stack.
//
// Depth bound (docs/algorithm.md, tested): every child of a split has a
// larger sum of vertex levels than its parent, and a tetrahedron can split
// only while two of its corners are below the maximum level L, so a chain of
// splits from an input tetrahedron is at most D = 4L - 1 long. The stack then
// never holds more than 1 + 7 D frames and the pool never more than
// 4 + 6 + 25 D vertices (the corners, the input's midpoints, and at most 25
// new midpoints per split on the chain); the capacities are computed from L,
// so they cannot overflow. The same holds for triangles with D = 3L - 1,
// 1 + 3 D frames and 3 + 3 + 9 D vertices.
//
// Split decisions are made once per edge per split: the parent's unsplit
// edges are known to be unsplit in the children, and each edge a template
// creates is decided once for all children that share it. The edge rules of
// RefineLimits (level, minimum and maximum length) come first; the edge
// decision cache and the criterion see only the edges they leave open (a
// criterion cheaper than the cache is asked directly, criterion.h). A
// criterion that can settle a whole tetrahedron (splits_no_edge, criterion.h)
// is asked first about each input, and on yes its six edges get the rules
// alone: most inputs far from a surface are then leaves at the cost of one
// test. Outcomes no branch predictor can learn (the rules, endpoint order, the
// criterion's answer, the face diagonals) are combined with bit operations
// instead of branches; a criterion that can decide two edges at once
// (criterion.h) is asked about every new edge, two at a time, with no branch
// at all. One multi-way branch on the split pattern's shape reaches code with
// the template's counts fixed at compile time for bisections (two thirds of
// all splits on a surface workload) and the five common larger shapes.
//
// Thread safety: a refiner owns mutable buffers; use one per thread.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "tetstream/core/criterion.h"
#include "tetstream/core/edge_order.h"
#include "tetstream/core/error.h"
#include "tetstream/core/tet_templates.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/triangle_templates.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

/// Thrown for inputs the engine cannot refine (inverted or degenerate
/// element, limits out of range).
class RefineError : public Error {
public:
    using Error::Error;
};

/// Largest accepted maximum level: keeps pool heights (frame pool marks) in 16 bits
/// (tet_pool_capacity(512) = 51185). Far beyond any useful refinement: each
/// level at least halves some edge, and a double runs out of bits to halve
/// after about a thousand.
inline constexpr std::uint32_t kLevelCeiling = 512;

/// Largest accepted RefineLimits::shape_slack, but for kNoShapeRule.
inline constexpr std::uint32_t kMaxShapeSlack = 16;
/// RefineLimits::shape_slack that turns the shape rule off: for tests and
/// studies of the criteria alone (the command line never sets it). Without
/// the rule, criteria such as `crossing` flatten tetrahedra until they are
/// degenerate.
inline constexpr std::uint32_t kNoShapeRule = 0xFFFFFFFFu;

/// The shape rule (RefineLimits::shape_slack, docs/algorithm.md): true iff
/// the criterion may not split the edge (a, b) of squared length
/// `length2`, whose biased exponent exceeds min(size a, size b) + 2 slack
/// (never when both ends are input vertices). Integer bits only, so it is
/// the same in every tetrahedron that holds the edge.
[[gnu::always_inline]] inline bool shape_rule_refuses(const Vertex& a, const Vertex& b, double length2,
                                                      std::int32_t twice_slack) {
    const std::int32_t size = a.size_exponent < b.size_exponent ? a.size_exponent : b.size_exponent;
    return biased_exponent(length2) > size + twice_slack;
}

/// 2 shape_slack for shape_rule_refuses; kNoShapeRule gives a bound no
/// exponent reaches.
constexpr std::int32_t twice_shape_slack(std::uint32_t shape_slack) {
    return shape_slack == kNoShapeRule ? std::int32_t(1) << 20 : 2 * static_cast<std::int32_t>(shape_slack);
}

/// How configuration 6 cuts its inner octahedron.
enum class OctahedronDiagonal : std::uint8_t {
    shortest,  ///< the shortest of the three diagonals (strict edge order): bounded quality
    first,     ///< always the diagonal between the midpoints of edges 0 and 5 (for studies)
};

/// Edge rules the engine applies around every criterion, and engine settings.
/// An edge (a, b) splits iff
///     max(level a, level b) < max_level  and  |b - a| > min_length  and
///     (|b - a| > max_length  or  (shaped(a, b)  and  criterion(a, b))),
/// where shaped(a, b) is the shape rule (see `shape_slack`).
/// Each rule is a function of the edge alone (squared lengths from
/// squared_length), so they keep conformity.
struct RefineLimits {
    /// No vertex beyond max_level is created; this also bounds the stack.
    std::uint32_t max_level = 30;
    /// Edges no longer than this never split (0: no limit).
    double min_length = 0.0;
    /// Edges longer than this always split, whatever the criterion (infinity:
    /// no limit). Still subject to max_level.
    double max_length = std::numeric_limits<double>::infinity();
    OctahedronDiagonal octahedron_diagonal = OctahedronDiagonal::shortest;
    /// The shape rule (docs/algorithm.md): the criterion may not split an
    /// edge longer than about 2^shape_slack times the size an endpoint has
    /// earned (Vertex::size_exponent: half the shortest edge it descends
    /// through, halved again for every midpoint between). Refinement that
    /// halves its edges as it goes deeper is never refused; a criterion that
    /// cuts tetrahedra again and again without shrinking their edges, which
    /// flattens them, is stopped after about shape_slack such cuts. The
    /// rules that force a split (maximum length) are not refused. A function
    /// of the edge alone, so it keeps conformity. At most kMaxShapeSlack.
    std::uint32_t shape_slack = 2;
    /// log2 of the number of entries of the edge decision cache (0: none).
    /// The cache remembers criterion answers for recently seen edges, across
    /// input elements, so an edge shared by neighbouring (sub)tetrahedra is
    /// given to the criterion once instead of once per tetrahedron. Valid
    /// because a decision is a function of the edge alone; 32 bytes an entry.
    /// A refiner's cache holds one criterion's answers: refine with another
    /// criterion through another refiner.
    std::uint32_t edge_cache_bits = 12;
};

/// What a refiner did, summed over calls until reset.
struct RefineCounters {
    std::uint64_t inputs = 0;       ///< elements refined
    std::uint64_t leaves = 0;       ///< elements sent to the sink
    std::uint64_t splits = 0;       ///< interior nodes of the refinement trees
    std::uint64_t decisions = 0;    ///< edge decisions (every rule included)
    std::uint64_t evaluations = 0;  ///< criterion answers computed (a pair decision counts two)
    std::uint64_t cache_hits = 0;   ///< criterion answers found in the edge cache
    std::uint64_t settled = 0;      ///< inputs whose edges the criterion settled at once (splits_no_edge)
    std::uint64_t midpoints = 0;    ///< vertices created
    std::uint32_t max_depth = 0;    ///< longest chain of splits below an input
    std::uint32_t max_stack = 0;    ///< most frames on the stack at once
    std::uint32_t max_pool = 0;     ///< most vertices in the pool at once

    void merge(const RefineCounters& o) {
        inputs += o.inputs;
        leaves += o.leaves;
        splits += o.splits;
        decisions += o.decisions;
        evaluations += o.evaluations;
        cache_hits += o.cache_hits;
        settled += o.settled;
        midpoints += o.midpoints;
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
    return 4 + 6 + kMaxNewEdges * tet_depth_bound(max_level);
}
constexpr std::uint32_t tri_depth_bound(std::uint32_t max_level) {
    return max_level == 0 ? 0 : 3 * max_level - 1;
}
constexpr std::uint32_t tri_stack_capacity(std::uint32_t max_level) {
    return 1 + 3 * tri_depth_bound(max_level);
}
constexpr std::uint32_t tri_pool_capacity(std::uint32_t max_level) {
    return 3 + 3 + kMaxTriNewEdges * tri_depth_bound(max_level);
}

static_assert(tet_pool_capacity(kLevelCeiling) <= 65535 && tet_stack_capacity(kLevelCeiling) <= 65535);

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

/// kTetChildMaskBits[template][i]: byte c has bit k set iff child c's edge k
/// is the template's new edge i. The split masks of all children are then
/// the OR of these words over the new edges that split, one word per split
/// edge instead of six lookups per child.
constexpr std::array<std::array<std::uint64_t, kMaxNewEdges>, kTetTemplateCount> make_tet_child_mask_bits() {
    std::array<std::array<std::uint64_t, kMaxNewEdges>, kTetTemplateCount> table{};
    for (int t = 0; t < kTetTemplateCount; ++t)
        for (int c = 0; c < kTetTemplates[t].child_count; ++c)
            for (int k = 0; k < 6; ++k)
                if (kTetTemplates[t].child_edge[c][k] != kParentEdge)
                    table[t][kTetTemplates[t].child_edge[c][k]] |= std::uint64_t(1) << (8 * c + k);
    return table;
}
inline constexpr auto kTetChildMaskBits = make_tet_child_mask_bits();

/// The same for the triangle plans, kTriChildMaskBits[mask][longer][i].
constexpr std::array<std::array<std::array<std::uint32_t, kMaxTriNewEdges>, 3>, 8> make_tri_child_mask_bits() {
    std::array<std::array<std::array<std::uint32_t, kMaxTriNewEdges>, 3>, 8> table{};
    for (int m = 0; m < 8; ++m)
        for (int l = 0; l < 3; ++l) {
            const TriSplitPlan& plan = kTriPlans[m][l];
            for (int c = 0; c < plan.split.child_count; ++c)
                for (int k = 0; k < 3; ++k)
                    if (plan.child_edge[c][k] != kTriParentEdge)
                        table[m][l][plan.child_edge[c][k]] |= std::uint32_t(1) << (8 * c + k);
        }
    return table;
}
inline constexpr auto kTriChildMaskBits = make_tri_child_mask_bits();

/// A bisection (one split edge) creates its two half edges and the two edges
/// from the midpoint to the opposite corners, and has two children: the
/// engine's bisection path relies on these counts, checked here on the table.
inline constexpr int kBisectionNewEdges = 4;
constexpr bool bisection_counts_hold() {
    for (int e = 0; e < 6; ++e) {
        const std::int16_t index = kTetTemplateIndex[1u << e][0];
        if (index < 0 || kTetTemplates[index].new_edge_count != kBisectionNewEdges ||
            kTetTemplates[index].child_count != 2)
            return false;
    }
    return true;
}
static_assert(bisection_counts_hold());

/// The new edges of the bisection of edge e, as an edge list: edge k joins
/// corner k to the midpoint (local point 4 + e). Its endpoints are then
/// known without reading the template, which takes two dependent loads off
/// the path from a popped frame to its first decision.
struct BisectionEdges {
    std::uint8_t midpoint;
    constexpr std::array<std::uint8_t, 2> operator[](int k) const { return {static_cast<std::uint8_t>(k), midpoint}; }
};

/// The bisection templates list their new edges in that order.
constexpr bool bisection_edges_hold() {
    for (int e = 0; e < 6; ++e) {
        const TetSplitTemplate& t = kTetTemplates[kTetTemplateIndex[1u << e][0]];
        const BisectionEdges edges{static_cast<std::uint8_t>(4 + e)};
        for (int k = 0; k < kBisectionNewEdges; ++k)
            if (t.new_edges[k] != edges[k]) return false;
    }
    return true;
}
static_assert(bisection_edges_hold());

/// The other shapes the engine compiles with fixed counts: every template
/// with `new_edges` new edges has `children` children.
constexpr bool shape_counts_hold(int new_edges, int children) {
    bool seen = false;
    for (int t = 0; t < kTetTemplateCount; ++t)
        if (kTetTemplates[t].new_edge_count == new_edges) {
            if (kTetTemplates[t].child_count != children) return false;
            seen = true;
        }
    return seen;
}
static_assert(shape_counts_hold(8, 3) && shape_counts_hold(12, 4) && shape_counts_hold(17, 6) &&
              shape_counts_hold(21, 7) && shape_counts_hold(25, 8));

/// What the engine's dispatch needs to know of a split mask before the
/// diagonals are chosen: its shape when every template of the mask has the
/// same counts and the same number of faces with two split edges.
enum class MaskShape : std::uint8_t {
    other,          ///< counts vary with the mask or the diagonals: generic path
    bisection,      ///< one split edge: 4 new edges, 2 children, no face to decide
    adjacent_pair,  ///< two split edges sharing a corner: 8 new edges, 3 children, 1 face
    five,           ///< five split edges (configuration 5): 21 new edges, 7 children, 2 faces
    octahedron,     ///< all six (configuration 6): 25 new edges, 8 children, the diagonal
};

/// True iff every template of `mask` has `new_edges` new edges.
constexpr bool mask_has_counts(unsigned mask, int new_edges) {
    bool seen = false;
    for (int slot = 0; slot < 16; ++slot) {
        const std::int16_t index = kTetTemplateIndex[mask][slot];
        if (index < 0) continue;
        if (kTetTemplates[index].new_edge_count != new_edges) return false;
        seen = true;
    }
    return seen;
}

constexpr std::array<MaskShape, 64> make_mask_shapes() {
    std::array<MaskShape, 64> table{};
    for (unsigned mask = 1; mask < 64; ++mask) {
        const int faces = kMaskFaces[mask].count;
        if (std::popcount(mask) == 1 && mask_has_counts(mask, kBisectionNewEdges) && faces == 0)
            table[mask] = MaskShape::bisection;
        else if (mask_has_counts(mask, 8) && faces == 1)
            table[mask] = MaskShape::adjacent_pair;
        else if (mask_has_counts(mask, 21) && faces == 2)
            table[mask] = MaskShape::five;
        else if (mask == 63 && mask_has_counts(mask, 25))
            table[mask] = MaskShape::octahedron;
    }
    return table;
}
inline constexpr auto kMaskShape = make_mask_shapes();

/// Every mask of those shapes is covered: six bisections, twelve adjacent
/// pairs (two edges of one face), six fives, one octahedron.
constexpr bool mask_shapes_cover() {
    int n[5] = {};
    for (unsigned mask = 1; mask < 64; ++mask)
        ++n[static_cast<int>(kMaskShape[mask])];
    return n[1] == 6 && n[2] == 12 && n[3] == 6 && n[4] == 1;
}
static_assert(mask_shapes_cover());

/// Strict "edge (a, b) is shorter than edge (c, d)", computing keys only on a
/// length tie.
inline bool edge_shorter(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
    const double ab2 = squared_length(a, b), cd2 = squared_length(c, d);
    // Ties are rare (equal lengths); the comparison itself is a coin toss,
    // so it is returned as a value, not branched on.
    if (ab2 == cd2) [[unlikely]]
        return shorter(edge_rank(a, b), edge_rank(c, d));
    return ab2 < cd2;
}

/// The slot (face-diagonal bits) of split mask `mask` for the points at[]
/// of a frame: bit f set when the second split edge of face f (kMaskFaces)
/// is the longer one. kFaces is the mask's number of faces with two split
/// edges when the caller knows it at compile time, -1 otherwise.
template <int kFaces>
[[gnu::always_inline]] inline unsigned face_slot(const Vertex* const* at, unsigned mask) {
    const MaskFaces& faces = kMaskFaces[mask];
    const int count = kFaces >= 0 ? kFaces : faces.count;
    unsigned slot = 0;
    for (int i = 0; i < count; ++i) {
        const auto& fs = faces.face_first_second[i];
        const auto& e1 = kTetEdgeCorners[fs[1]];
        const auto& e2 = kTetEdgeCorners[fs[2]];
        // A coin toss to a branch predictor: ORed in.
        slot |= static_cast<unsigned>(edge_shorter(*at[e1[0]], *at[e1[1]], *at[e2[0]], *at[e2[1]])) << fs[0];
    }
    return slot;
}

/// The template for a split mask and slot; every pair a strict order can
/// produce has one, so the throw is an invariant check.
[[gnu::always_inline]] inline std::int16_t template_index(unsigned mask, unsigned slot) {
    const std::int16_t index = kTetTemplateIndex[mask][slot];
    if (index < 0)
        throw RefineError("no subdivision template for split mask " + std::to_string(mask) + " slot " +
                          std::to_string(slot));
    return index;
}

/// A tetrahedron waiting to be split: the addresses in the pool of its local
/// points, corners 0-3 then the midpoints of its edges 4 + e (valid where
/// mask has edge e's bit). Addresses rather than pool indices: every vertex
/// access of a split is then one load, with no index scaled by the vertex
/// size, and a pop needs no conversion.
struct alignas(16) TetFrame {
    std::array<const Vertex*, 10> at;
    std::uint16_t pool_mark;  ///< pool height this frame's vertices need
    std::uint16_t depth;      ///< splits above it
    std::uint8_t mask;        ///< decided split pattern, never 0
};

/// A copy of a frame on the stack (the children are pushed over the popped
/// slot), read field by field with loads of the widths its stores had. The
/// frame was usually written by the split just before, with 8-byte stores;
/// the 16-byte loads a plain struct copy compiles to would each span two of
/// them, and a store buffer forwards a load from one store only: every pop
/// would wait for its frame to reach the cache. The empty asm keeps the
/// compiler from merging the loads again.
inline TetFrame pop_frame(const TetFrame& slot) {
    TetFrame frame;
    for (int k = 0; k < 10; ++k) {
        const Vertex* p = slot.at[k];
#if defined(__GNUC__)
        asm("" : "+r"(p));
#endif
        frame.at[k] = p;
    }
    frame.pool_mark = slot.pool_mark;
    frame.depth = slot.depth;
    frame.mask = slot.mask;
    return frame;
}

struct alignas(16) TriFrame {
    std::array<std::uint16_t, 3> v;
    std::array<std::uint16_t, 3> mid;
    std::uint16_t pool_mark;
    std::uint16_t depth;
    std::uint8_t mask;
};

/// Direct-mapped cache of criterion answers keyed by edge. The tag is a
/// symmetric function of the endpoint keys (xor of the low words, sum of the
/// high words with the decision in its lowest bit), so no sorting is needed;
/// two distinct edges share a tag with probability about 2^-127, the order of
/// a key collision. An empty slot holds t0 = 0, t1 = all ones, which a real
/// edge matches only if its keys' low words are equal and their high words
/// sum to all ones (or one less): the same 2^-127.
class EdgeDecisionCache {
public:
    /// 32 bytes: the tag, and the value an EdgeValueCriterion keeps for
    /// the edge's midpoint (unused otherwise).
    struct alignas(32) Entry {
        std::uint64_t t0, t1;
        double kept;
    };
    explicit EdgeDecisionCache(std::uint32_t bits)
        : mask_(bits ? (std::uint64_t(1) << bits) - 1 : 0), entries_(bits ? new Entry[mask_ + 1] : nullptr) {
        for (std::uint64_t i = 0; bits && i <= mask_; ++i)
            entries_[i] = {0, ~std::uint64_t(0), 0.0};
    }
    Entry* entries() const { return entries_.get(); }
    std::uint64_t mask() const { return mask_; }

private:
    std::uint64_t mask_;
    std::unique_ptr<Entry[]> entries_;
};

/// Split decisions for one refine() call: the edge rules, the cache, the
/// criterion, with the counters in locals (the compiler cannot keep members
/// in registers across stores into vertices, which are also 64-bit words).
template <class Criterion>
struct EdgeDecider {
    /// The criterion keeps a value per edge: decided edges leave theirs in kept[].
    static constexpr bool kKeepsValues = EdgeValueCriterion<Criterion>;

    Criterion& criterion;
    std::uint32_t max_level;
    double min_length2;
    double max_length2;
    bool has_max_length;
    std::int32_t shape_slack2;  ///< twice_shape_slack
    EdgeDecisionCache::Entry* cache;
    std::uint64_t cache_mask;
    std::uint64_t decisions = 0;
    std::uint64_t evaluations = 0;
    std::uint64_t cache_hits = 0;
    /// kKeepsValues: kept[i] is the value kept for edge i of the last call
    /// that split it (NaN: none, the midpoint samples itself).
    std::array<double, 32> kept;

    EdgeDecider(Criterion& c, const RefineLimits& limits, const EdgeDecisionCache& edge_cache)
        : criterion(c),
          max_level(limits.max_level),
          min_length2(limits.min_length * limits.min_length),
          max_length2(limits.max_length * limits.max_length),
          has_max_length(!std::isinf(limits.max_length)),
          shape_slack2(twice_shape_slack(limits.shape_slack)),
          cache(edge_cache.entries()),
          cache_mask(edge_cache.mask()) {}

    /// The criterion's answer for (a, b); `value` receives the value it
    /// keeps for the edge (kKeepsValues only).
    bool evaluate(const Vertex& a, const Vertex& b, [[maybe_unused]] double& value) {
        ++evaluations;
        const Vertex* lo = &a;
        const Vertex* hi = &b;
        if constexpr (!SymmetricCriterion<Criterion>) {
            const CanonicalEdge edge = canonical_edge(a, b);
            lo = edge.lo;
            hi = edge.hi;
        }
        if constexpr (kKeepsValues)
            return static_cast<bool>(criterion.decide(*lo, *hi, value));
        else
            return static_cast<bool>(criterion(*lo, *hi));
    }

    /// evaluate() for a cache miss, out of line: the probe, inlined into
    /// the engine, stays small.
    [[gnu::noinline]] bool evaluate_missed(const Vertex& a, const Vertex& b, double& value) {
        return evaluate(a, b, value);
    }

    /// The criterion's answer for an edge the rules leave open, through the
    /// cache unless the criterion is cheaper than a lookup; `value` as for
    /// evaluate, from the cache on a hit.
    [[gnu::always_inline]] bool ask(const Vertex& a, const Vertex& b, double& value) {
        if constexpr (CheaperThanEdgeCache<Criterion>) return evaluate(a, b, value);
        if (!cache) return evaluate(a, b, value);
        const std::uint64_t t0 = a.key.lo ^ b.key.lo;
        const std::uint64_t t1 = (a.key.hi + b.key.hi) & ~std::uint64_t(1);
        EdgeDecisionCache::Entry& e = cache[(t0 ^ (t0 >> 29)) & cache_mask];
        if (e.t0 == t0 && (e.t1 & ~std::uint64_t(1)) == t1) {
            ++cache_hits;
            if constexpr (kKeepsValues) value = e.kept;
            return e.t1 & 1u;
        }
        const bool split = evaluate_missed(a, b, value);
        e.t0 = t0;
        e.t1 = t1 | std::uint64_t(split);
        if constexpr (kKeepsValues) e.kept = value;
        return split;
    }

    /// What the rules say of edges (*at[edge[i][0]], *at[edge[i][1]]), i < n:
    /// bit i of `open` set iff edge i is below the level limit and longer
    /// than the minimum length, of `forced` iff it is open and longer than
    /// the maximum length (it splits, the criterion unasked); the criterion
    /// may split the open edges the shape rule allows (`askable`).
    /// Without branches, two edges at a time: the outcomes are coin tosses
    /// to a branch predictor. `level_below` tells that every endpoint is
    /// below max_level, so the level rule need not be checked edge by edge.
    struct RuleMasks {
        std::uint32_t open;
        std::uint32_t forced;
        std::uint32_t askable;
    };

    /// The rules for one pair of edges: bits 0 and 1 of open (longer than
    /// the minimum), forced (longer than the maximum) and refused (by the
    /// shape rule), level rule aside.
    struct PairRules {
        std::uint32_t open, forced, refused;
    };
    [[gnu::always_inline]] PairRules pair_rules(const Vertex& a0, const Vertex& b0, const Vertex& a1,
                                                const Vertex& b1) const {
#if defined(__SSE2__)
        const __m128d length2 = squared_length_lanes(a0, b0, a1, b1);
        // The exponents, 0..2047, in the low 32 bits of each 64-bit lane,
        // against min(size a, size b) + 2 slack: signed 32-bit compares,
        // their results copied to the lanes' sign bits for movemask.
        const __m128i exponent = _mm_srli_epi64(_mm_castpd_si128(length2), 52);
        const __m128i limit = _mm_set_epi64x(size_limit(a1, b1), size_limit(a0, b0));
        const __m128i above = _mm_shuffle_epi32(_mm_cmpgt_epi32(exponent, limit), _MM_SHUFFLE(2, 2, 0, 0));
        return {static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, _mm_set1_pd(min_length2)))),
                static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, _mm_set1_pd(max_length2)))),
                static_cast<std::uint32_t>(_mm_movemask_pd(_mm_castsi128_pd(above)))};
#else
        const PairRules r0 = single_rules(a0, b0), r1 = single_rules(a1, b1);
        return {r0.open | r1.open << 1, r0.forced | r1.forced << 1, r0.refused | r1.refused << 1};
#endif
    }
    [[gnu::always_inline]] PairRules single_rules(const Vertex& a, const Vertex& b) const {
        const double length2 = squared_length(a, b);
        return {static_cast<std::uint32_t>(length2 > min_length2), static_cast<std::uint32_t>(length2 > max_length2),
                static_cast<std::uint32_t>(shape_rule_refuses(a, b, length2, shape_slack2))};
    }
    [[gnu::always_inline]] std::int64_t size_limit(const Vertex& a, const Vertex& b) const {
        return (a.size_exponent < b.size_exponent ? a.size_exponent : b.size_exponent) + shape_slack2;
    }

    template <class EdgeList>
    [[gnu::always_inline]] RuleMasks rule_masks(const Vertex* const* at, const EdgeList& edge, int n,
                                                bool level_below) const {
        std::uint32_t open = 0, forced = 0, refused = 0;
        int i = 0;
        for (; i + 1 < n; i += 2) {
            const PairRules r = pair_rules(*at[edge[i][0]], *at[edge[i][1]], *at[edge[i + 1][0]], *at[edge[i + 1][1]]);
            open |= r.open << i;
            forced |= r.forced << i;
            refused |= r.refused << i;
        }
        if (i < n) {
            const PairRules r = single_rules(*at[edge[i][0]], *at[edge[i][1]]);
            open |= r.open << i;
            forced |= r.forced << i;
            refused |= r.refused << i;
        }
        return finish_masks(at, edge, n, level_below, open, forced, refused);
    }

    template <class EdgeList>
    [[gnu::always_inline]] RuleMasks finish_masks(const Vertex* const* at, const EdgeList& edge, int n,
                                                  bool level_below, std::uint32_t open, std::uint32_t forced,
                                                  std::uint32_t refused) const {
        if (!level_below) open &= level_open(at, edge, n);
        forced &= open & (std::uint32_t(0) - static_cast<std::uint32_t>(has_max_length));
        return {open, forced, open & ~refused & ~forced};
    }

    /// Bit i set iff edge i is below the level limit.
    template <class EdgeList>
    [[gnu::always_inline]] std::uint32_t level_open(const Vertex* const* at, const EdgeList& edge, int n) const {
        std::uint32_t open = 0;
        for (int i = 0; i < n; ++i) {
            const Vertex& a = *at[edge[i][0]];
            const Vertex& b = *at[edge[i][1]];
            open |= static_cast<std::uint32_t>((a.level > b.level ? a.level : b.level) < max_level) << i;
        }
        return open;
    }

    /// Decides the edges (*at[edge[i][0]], *at[edge[i][1]]),
    /// i < n; bit i of the result is set iff edge i splits. The rules are
    /// applied to all edges first (rule_masks); only the open ones that no
    /// rule forces go on to the criterion, except for a
    /// PairDecidingCriterion (decide_all_in_pairs).
    template <class EdgeList>
    [[gnu::always_inline]] std::uint32_t operator()(const Vertex* const* at, const EdgeList& edge, int n,
                                                    bool level_below) {
        decisions += static_cast<std::uint64_t>(n);
        if constexpr (PairDecidingCriterion<Criterion>) return decide_all_in_pairs(at, edge, n, level_below);
        const RuleMasks rules = rule_masks(at, edge, n, level_below);
        // Forced splits are rare (a maximum length): a branch that predicts well.
        for (std::uint32_t rest = rules.forced; rest != 0; rest &= rest - 1) [[unlikely]]
            kept[std::countr_zero(rest)] = std::numeric_limits<double>::quiet_NaN();  // not asked: no value
        std::uint32_t decided = rules.forced;
        // The criterion's answers are coin tosses too: OR them in.
        for (std::uint32_t rest = rules.askable; rest != 0; rest &= rest - 1) {
            const int i = std::countr_zero(rest);
            decided |= static_cast<std::uint32_t>(ask(*at[edge[i][0]], *at[edge[i][1]], kept[i])) << i;
        }
        return decided;
    }

    /// The decisions of operator() for edges the criterion is known not to
    /// split: only the forcing rules split them, and they keep no value.
    template <class EdgeList>
    std::uint32_t by_rules_alone(const Vertex* const* at, const EdgeList& edge, int n, bool level_below) {
        decisions += static_cast<std::uint64_t>(n);
        if (!has_max_length) return 0;
        const std::uint32_t decided = rule_masks(at, edge, n, level_below).forced;
        for (std::uint32_t rest = decided; rest != 0; rest &= rest - 1)
            kept[std::countr_zero(rest)] = std::numeric_limits<double>::quiet_NaN();  // not asked: no value
        return decided;
    }

    /// For a PairDecidingCriterion: the criterion on every edge, two at a
    /// time, and the rules ORed and ANDed in, with no branch on any answer.
    /// The rules run in the same pass (rule_masks), so the compiler loads
    /// each pair's endpoints once for both.
    template <class EdgeList>
    [[gnu::always_inline]] std::uint32_t decide_all_in_pairs(const Vertex* const* at, const EdgeList& edge, int n,
                                                             bool level_below) {
        evaluations += static_cast<std::uint64_t>(n);
        std::uint32_t said = 0, open = 0, forced = 0;
        int i = 0;
#if defined(__SSE2__)
        const __m128d min2 = _mm_set1_pd(min_length2), max2 = _mm_set1_pd(max_length2);
#endif
        for (; i + 1 < n; i += 2) {
            const Vertex& a0 = *at[edge[i][0]];
            const Vertex& b0 = *at[edge[i][1]];
            const Vertex& a1 = *at[edge[i + 1][0]];
            const Vertex& b1 = *at[edge[i + 1][1]];
            said |= static_cast<std::uint32_t>(criterion.decide_pair(a0, b0, a1, b1)) << i;
#if defined(__SSE2__)
            const __m128d length2 = squared_length_lanes(a0, b0, a1, b1);
            open |= static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, min2))) << i;
            forced |= static_cast<std::uint32_t>(_mm_movemask_pd(_mm_cmpgt_pd(length2, max2))) << i;
#else
            const PairRules r = pair_rules(a0, b0, a1, b1);
            open |= r.open << i;
            forced |= r.forced << i;
#endif
        }
        if (i < n) {
            const Vertex& a = *at[edge[i][0]];
            const Vertex& b = *at[edge[i][1]];
            said |= static_cast<std::uint32_t>(static_cast<bool>(criterion(a, b))) << i;
            const PairRules r = single_rules(a, b);
            open |= r.open << i;
            forced |= r.forced << i;
        }
        const RuleMasks rules = finish_masks(at, edge, n, level_below, open, forced, 0);
        // The shape rule only for the edges the criterion would split, a
        // few in ten: cheaper one by one than for every edge in the lanes.
        std::uint32_t split = rules.askable & said;
        for (std::uint32_t rest = split; rest != 0; rest &= rest - 1) {
            const int k = std::countr_zero(rest);
            const Vertex& a = *at[edge[k][0]];
            const Vertex& b = *at[edge[k][1]];
            if (shape_rule_refuses(a, b, squared_length(a, b), shape_slack2)) split &= ~(1u << k);
        }
        return rules.forced | split;
    }
};

inline void check_limits(const RefineLimits& limits) {
    if (limits.edge_cache_bits > 24)
        throw RefineError("edge_cache_bits " + std::to_string(limits.edge_cache_bits) + " exceeds 24");
    if (limits.max_level > kLevelCeiling)
        throw RefineError("max_level " + std::to_string(limits.max_level) + " exceeds the ceiling " +
                          std::to_string(kLevelCeiling));
    if (!(limits.min_length >= 0.0) || std::isinf(limits.min_length))
        throw RefineError("min_length must be finite and non-negative");
    if (!(limits.max_length > 0.0)) throw RefineError("max_length must be positive (infinity: no limit)");
    if (limits.shape_slack > kMaxShapeSlack && limits.shape_slack != kNoShapeRule)
        throw RefineError("shape_slack " + std::to_string(limits.shape_slack) + " exceeds " +
                          std::to_string(kMaxShapeSlack));
}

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

    [[noreturn]] static void throw_capacity(const char* what, std::uint32_t capacity) {
        throw RefineError(std::string("refinement ") + what + " capacity " + std::to_string(capacity) + " exceeded");
    }

    RefineLimits limits_;
    std::uint32_t stack_capacity_;
    std::uint32_t pool_capacity_;
    std::unique_ptr<Frame[]> stack_;
    std::unique_ptr<Vertex[]> pool_;
    EdgeDecisionCache cache_;
    RefineCounters counters_;
};

}  // namespace detail

/// Tag for refine(): the corners already carry the criterion's samples
/// (criterion.sample was applied to each), so the engine does not sample
/// them again. A caller holding a chunk of vertices samples each once and
/// saves the work for every other tetrahedron that shares it.
struct CornersSampled {};
inline constexpr CornersSampled corners_sampled{};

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
    void refine(const std::array<Vertex, 4>& corners, Criterion& criterion, Sink& sink) {
        refine_from<true>({&corners[0], &corners[1], &corners[2], &corners[3]}, criterion, sink);
    }
    /// The same with corners sampled by the caller.
    template <EdgeCriterion Criterion, TetLeafSink Sink>
    void refine(const std::array<Vertex, 4>& corners, Criterion& criterion, Sink& sink, CornersSampled) {
        refine_from<false>({&corners[0], &corners[1], &corners[2], &corners[3]}, criterion, sink);
    }
    /// The tetrahedron (vertices[corner[0]], ..., vertices[corner[3]]) of an
    /// indexed mesh whose vertices the caller has sampled (a chunk's, each
    /// sampled once): the corners are copied once, into the engine's pool,
    /// instead of into an array first.
    template <EdgeCriterion Criterion, TetLeafSink Sink>
    void refine(const Vertex* vertices, const std::array<std::uint32_t, 4>& corner, Criterion& criterion, Sink& sink,
                CornersSampled) {
        refine_from<false>({&vertices[corner[0]], &vertices[corner[1]], &vertices[corner[2]], &vertices[corner[3]]},
                           criterion, sink);
    }

private:
    template <bool kSampleCorners, class Criterion, class Sink>
    void refine_from(const std::array<const Vertex*, 4>& corners, Criterion& criterion, Sink& sink);
};

/// Refines triangles depth-first by the triangle rule (paper §2); the same
/// design as TetRefiner. Input triangles must be non-degenerate.
class TriRefiner : public detail::RefinerState<detail::TriFrame> {
public:
    explicit TriRefiner(RefineLimits limits = {})
        : RefinerState(limits, tri_stack_capacity(limits.max_level), tri_pool_capacity(limits.max_level)) {}

    /// input_faces of corner i gets the bits of the triangle edges through it.
    template <EdgeCriterion Criterion, TriLeafSink Sink>
    void refine(const std::array<Vertex, 3>& corners, Criterion& criterion, Sink& sink) {
        refine_from<true>(corners, criterion, sink);
    }
    template <EdgeCriterion Criterion, TriLeafSink Sink>
    void refine(const std::array<Vertex, 3>& corners, Criterion& criterion, Sink& sink, CornersSampled) {
        refine_from<false>(corners, criterion, sink);
    }

private:
    template <bool kSampleCorners, class Criterion, class Sink>
    void refine_from(const std::array<Vertex, 3>& corners, Criterion& criterion, Sink& sink);
};

// ---------------------------------------------------------------------------

namespace detail {

/// Creates the midpoint of (a, b) at pool[top] and samples it, from the
/// value kept for the edge if the criterion keeps one.
template <class Criterion>
inline void emit_midpoint(const Vertex& a, const Vertex& b, Vertex& m, Criterion& criterion,
                          [[maybe_unused]] const double& kept) {
    make_midpoint(a, b, m);
    if constexpr (EdgeDecider<Criterion>::kKeepsValues)
        criterion.sample_midpoint(m, kept);
    else if constexpr (SamplingCriterion<Criterion>)
        criterion.sample(m);
}

}  // namespace detail

template <bool kSampleCorners, class Criterion, class Sink>
void TetRefiner::refine_from(const std::array<const Vertex*, 4>& corners, Criterion& criterion, Sink& sink) {
    Vertex* const pool = pool_.get();
    detail::TetFrame* const stack = stack_.get();
    for (int i = 0; i < 4; ++i) {
        pool[i] = *corners[i];
        pool[i].input_faces = 0xFu & ~(1u << i);
        if constexpr (kSampleCorners && SamplingCriterion<Criterion>) criterion.sample(pool[i]);
    }
    if (!(orient3d(pool[0].position, pool[1].position, pool[2].position, pool[3].position) > 0.0))
        throw RefineError("tetrahedron is inverted or degenerate (orientation <= 0)");
    detail::EdgeDecider<Criterion> decide(criterion, limits_, cache_);

    detail::TetFrame root{{pool, pool + 1, pool + 2, pool + 3}, 4, 0, 0};
    std::uint32_t top = 4;
    const std::uint32_t root_level = std::max({pool[0].level, pool[1].level, pool[2].level, pool[3].level});
    const bool root_below = root_level < limits_.max_level;
    std::uint64_t settled = 0;
    if constexpr (TetrahedronSettlingCriterion<Criterion>) {
        // Most inputs far from a surface end here, as leaves: one test
        // instead of six probes.
        settled = criterion.splits_no_edge(pool[0], pool[1], pool[2], pool[3]);
        root.mask =
            static_cast<std::uint8_t>(settled ? decide.by_rules_alone(root.at.data(), kTetEdgeCorners, 6, root_below)
                                              : decide(root.at.data(), kTetEdgeCorners, 6, root_below));
    } else {
        root.mask = static_cast<std::uint8_t>(decide(root.at.data(), kTetEdgeCorners, 6, root_below));
    }
    for (unsigned rest = root.mask; rest != 0; rest &= rest - 1) {
        const int e = std::countr_zero(rest);
        detail::emit_midpoint(pool[kTetEdgeCorners[e][0]], pool[kTetEdgeCorners[e][1]], pool[top], criterion,
                              decide.kept[e]);
        root.at[4 + e] = &pool[top++];
    }
    if (root.mask == 0) {
        sink(pool[0], pool[1], pool[2], pool[3]);
        // A root leaf (most inputs far from a surface): only the counters
        // it moves.
        ++counters_.inputs;
        ++counters_.leaves;
        counters_.decisions += decide.decisions;
        counters_.evaluations += decide.evaluations;
        counters_.cache_hits += decide.cache_hits;
        counters_.settled += settled;
        counters_.max_stack = std::max<std::uint32_t>(counters_.max_stack, 1);
        counters_.max_pool = std::max<std::uint32_t>(counters_.max_pool, 4);
        return;
    }
    root.pool_mark = static_cast<std::uint16_t>(top);
    std::uint64_t leaves = 0, splits = 0, midpoints = top - 4;
    std::uint32_t max_stack = 1, max_pool = top, max_depth = 0;
    stack[0] = root;
    std::uint32_t sp = 1;

    // The current split's new midpoints, indexed like child_edge
    // (kParentEdge, 31, included). Entries of edges that do not split are
    // stale or null but never read: a child's mask has no bit for them.
    // Cleared once here, not per split.
    std::array<const Vertex*, 32> new_mid{};

    // One split: decide the template's new edges once for all children,
    // create the midpoints of those that split, and push the children that
    // split again (the others are leaves). kNewEdges and kChildren are the
    // template's counts when known at compile time (bisections, two thirds
    // of all splits, and the five common larger shapes), 0 otherwise; the
    // loops then unroll. new_edges lists the new edges' endpoints as local
    // points, in the template's order: the template's own list, or
    // BisectionEdges.
    auto apply = [&]<int kNewEdges, int kChildren, class EdgeList>(
        const detail::TetFrame& frame, int index, const EdgeList& new_edges) __attribute__((always_inline)) {
        const Vertex* const* at = frame.at.data();
        const TetSplitTemplate& t = kTetTemplates[index];
        const int new_edge_count = kNewEdges ? kNewEdges : t.new_edge_count;
        const int child_count = kChildren ? kChildren : t.child_count;
        top = frame.pool_mark;
        if (top + new_edge_count > pool_capacity_)
            throw_capacity("vertex pool", pool_capacity_);  // excluded by the bound
        // The new edges' endpoints are the corners and midpoints one level above.
        const std::uint32_t corner_level =
            std::max(std::max(at[0]->level, at[1]->level), std::max(at[2]->level, at[3]->level));
        const std::uint32_t decided = decide(at, new_edges, new_edge_count, corner_level + 1 < limits_.max_level);
        const auto& mask_bits = detail::kTetChildMaskBits[index];
        std::uint64_t child_masks = 0;
        for (std::uint32_t rest = decided; rest != 0; rest &= rest - 1) {
            const int i = std::countr_zero(rest);
            detail::emit_midpoint(*at[new_edges[i][0]], *at[new_edges[i][1]], pool[top], criterion, decide.kept[i]);
            new_mid[i] = &pool[top++];
            child_masks |= mask_bits[i];
        }
        midpoints += top - frame.pool_mark;

        if (sp + child_count > stack_capacity_) throw_capacity("stack", stack_capacity_);  // excluded by the bound
        const std::uint16_t depth = static_cast<std::uint16_t>(frame.depth + 1);
        for (int c = child_count - 1; c >= 0; --c) {
            const auto& corner = t.children[c];
            const std::uint8_t mask = static_cast<std::uint8_t>(child_masks >> (8 * c));
            if (mask == 0) {
                sink(*at[corner[0]], *at[corner[1]], *at[corner[2]], *at[corner[3]]);
                ++leaves;
                continue;
            }
            const auto& edge = t.child_edge[c];
            detail::TetFrame& child = stack[sp++];
            for (int k = 0; k < 4; ++k)
                child.at[k] = at[corner[k]];
            for (int k = 0; k < 6; ++k)
                child.at[4 + k] = new_mid[edge[k]];
            child.mask = mask;
            child.pool_mark = static_cast<std::uint16_t>(top);
            child.depth = depth;
        }
        max_stack = std::max(max_stack, sp + 1);
        max_pool = std::max(max_pool, top);
        max_depth = std::max<std::uint32_t>(max_depth, depth);
    };

    // A split whose new edges are read from its template.
    auto apply_template = [&]<int kNewEdges, int kChildren>(const detail::TetFrame& frame, int index)
        __attribute__((always_inline)) {
        apply.template operator()<kNewEdges, kChildren>(frame, index, kTetTemplates[index].new_edges);
    };

    while (sp != 0) {
        const detail::TetFrame frame = detail::pop_frame(stack[--sp]);
        const Vertex* const* at = frame.at.data();
        ++splits;
        // One multi-way branch on the split pattern's shape (detail::kMaskShape)
        // reaches code with the template's counts, and the number of faces
        // whose diagonal the order decides, fixed at compile time: no loop
        // whose trip count varies split to split.
        switch (detail::kMaskShape[frame.mask]) {
            case detail::MaskShape::bisection:
                // No face has two split edges, so no diagonal to choose.
                apply.template operator()<detail::kBisectionNewEdges, 2>(
                    frame, kTetTemplateIndex[frame.mask][0],
                    detail::BisectionEdges{static_cast<std::uint8_t>(4 + std::countr_zero(frame.mask))});
                break;
            case detail::MaskShape::adjacent_pair:
                apply_template.template operator()<8, 3>(
                    frame, detail::template_index(frame.mask, detail::face_slot<1>(at, frame.mask)));
                break;
            case detail::MaskShape::five:
                apply_template.template operator()<21, 7>(
                    frame, detail::template_index(frame.mask, detail::face_slot<2>(at, frame.mask)));
                break;
            case detail::MaskShape::octahedron: {
                unsigned slot = 0;
                if (limits_.octahedron_diagonal == OctahedronDiagonal::shortest)
                    for (unsigned d = 1; d < 3; ++d)
                        slot = detail::edge_shorter(*at[4 + d], *at[9 - d], *at[4 + slot], *at[9 - slot]) ? d : slot;
                apply_template.template operator()<25, 8>(frame, detail::template_index(frame.mask, slot));
                break;
            }
            default: {
                // The other shapes, whose counts vary with the mask or the
                // slot: 12, 13 and 17 new edges (three or four split edges)
                // and 9 (two opposite ones).
                const std::int16_t index = detail::template_index(frame.mask, detail::face_slot<-1>(at, frame.mask));
                switch (kTetTemplates[index].new_edge_count) {
                    case 12:
                        apply_template.template operator()<12, 4>(frame, index);
                        break;
                    case 17:
                        apply_template.template operator()<17, 6>(frame, index);
                        break;
                    default:
                        apply_template.template operator()<0, 0>(frame, index);
                }
            }
        }
    }
    counters_.merge({1, leaves, splits, decide.decisions, decide.evaluations, decide.cache_hits, settled, midpoints,
                     max_depth, max_stack, max_pool});
}

template <bool kSampleCorners, class Criterion, class Sink>
void TriRefiner::refine_from(const std::array<Vertex, 3>& corners, Criterion& criterion, Sink& sink) {
    Vertex* const pool = pool_.get();
    detail::TriFrame* const stack = stack_.get();
    for (int i = 0; i < 3; ++i) {
        pool[i] = corners[i];
        pool[i].input_faces = 0;
        for (int e = 0; e < 3; ++e)
            if (kTriEdgeCorners[e][0] == i || kTriEdgeCorners[e][1] == i) pool[i].input_faces |= 1u << e;
        if constexpr (kSampleCorners && SamplingCriterion<Criterion>) criterion.sample(pool[i]);
    }
    if (!(triangle_area(pool[0].position, pool[1].position, pool[2].position) > 0.0))
        throw RefineError("triangle is degenerate (zero area)");
    detail::EdgeDecider<Criterion> decide(criterion, limits_, cache_);
    const Vertex* const corner_at[3] = {pool, pool + 1, pool + 2};

    detail::TriFrame root{{0, 1, 2}, {}, 3, 0, 0};
    std::uint32_t top = 3;
    const std::uint32_t root_level = std::max({pool[0].level, pool[1].level, pool[2].level});
    root.mask = static_cast<std::uint8_t>(decide(corner_at, kTriEdgeCorners, 3, root_level < limits_.max_level));
    for (unsigned rest = root.mask; rest != 0; rest &= rest - 1) {
        const int e = std::countr_zero(rest);
        detail::emit_midpoint(pool[kTriEdgeCorners[e][0]], pool[kTriEdgeCorners[e][1]], pool[top], criterion,
                              decide.kept[e]);
        root.mid[e] = static_cast<std::uint16_t>(top++);
    }
    if (root.mask == 0) {
        sink(pool[0], pool[1], pool[2]);
        counters_.merge({1, 1, 0, decide.decisions, decide.evaluations, decide.cache_hits, 0, 0, 0, 1, 3});
        return;
    }
    root.pool_mark = static_cast<std::uint16_t>(top);
    std::uint64_t leaves = 0, splits = 0, midpoints = top - 3;
    std::uint32_t max_stack = 1, max_pool = top, max_depth = 0;
    stack[0] = root;
    std::uint32_t sp = 1;

    while (sp != 0) {
        const detail::TriFrame frame = stack[--sp];
        ++splits;
        std::array<std::uint16_t, 6> point{frame.v[0],   frame.v[1],   frame.v[2],
                                           frame.mid[0], frame.mid[1], frame.mid[2]};
        std::array<const Vertex*, 6> at;
        for (int k = 0; k < 6; ++k)
            at[k] = pool + point[k];
        int longer = 0;
        if ((0x68u >> frame.mask) & 1u) {  // two edges split: masks 3, 5, 6
            const int first = std::countr_zero(static_cast<unsigned>(frame.mask));
            const int second = 31 - std::countl_zero(static_cast<unsigned>(frame.mask));
            const bool second_longer = detail::edge_shorter(
                pool[frame.v[kTriEdgeCorners[first][0]]], pool[frame.v[kTriEdgeCorners[first][1]]],
                pool[frame.v[kTriEdgeCorners[second][0]]], pool[frame.v[kTriEdgeCorners[second][1]]]);
            longer = second_longer ? second : first;
        }
        const TriSplitPlan& plan = kTriPlans[frame.mask][longer];

        top = frame.pool_mark;
        if (top + plan.new_edge_count > pool_capacity_) throw_capacity("vertex pool", pool_capacity_);
        const std::uint32_t corner_level =
            std::max({pool[frame.v[0]].level, pool[frame.v[1]].level, pool[frame.v[2]].level});
        const std::uint32_t decided =
            decide(at.data(), plan.new_edges, plan.new_edge_count, corner_level + 1 < limits_.max_level);
        const auto& mask_bits = detail::kTriChildMaskBits[frame.mask][longer];
        std::array<std::uint16_t, 32> new_mid{};
        std::uint32_t child_masks = 0;
        for (std::uint32_t rest = decided; rest != 0; rest &= rest - 1) {
            const int i = std::countr_zero(rest);
            detail::emit_midpoint(*at[plan.new_edges[i][0]], *at[plan.new_edges[i][1]], pool[top], criterion,
                                  decide.kept[i]);
            new_mid[i] = static_cast<std::uint16_t>(top++);
            child_masks |= mask_bits[i];
        }
        midpoints += top - frame.pool_mark;

        if (sp + plan.split.child_count > stack_capacity_) throw_capacity("stack", stack_capacity_);
        const std::uint16_t depth = static_cast<std::uint16_t>(frame.depth + 1);
        for (int c = plan.split.child_count - 1; c >= 0; --c) {
            const auto& corner = plan.split.children[c];
            const std::uint8_t mask = static_cast<std::uint8_t>(child_masks >> (8 * c));
            if (mask == 0) {
                sink(*at[corner[0]], *at[corner[1]], *at[corner[2]]);
                ++leaves;
                continue;
            }
            const auto& edge = plan.child_edge[c];
            detail::TriFrame& child = stack[sp++];
            for (int k = 0; k < 3; ++k)
                child.v[k] = point[corner[k]];
            for (int k = 0; k < 3; ++k)
                child.mid[k] = new_mid[edge[k]];
            child.mask = mask;
            child.pool_mark = static_cast<std::uint16_t>(top);
            child.depth = depth;
        }
        max_stack = std::max(max_stack, sp + 1);
        max_pool = std::max(max_pool, top);
        max_depth = std::max<std::uint32_t>(max_depth, depth);
    }
    counters_.merge({1, leaves, splits, decide.decisions, decide.evaluations, decide.cache_hits, 0, midpoints,
                     max_depth, max_stack, max_pool});
}

}  // namespace tetstream
