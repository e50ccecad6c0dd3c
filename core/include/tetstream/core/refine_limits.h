// tetstream — what the engine is told and what it reports: the edge rules
// around every criterion (level, lengths, shape), the engine's settings,
// its counters and its exception, and the stack and pool capacities that
// follow from the depth bound (docs/algorithm.md). The refiners themselves
// are in refine.h.
#pragma once

#include <cstdint>
#include <string>

#include "tetstream/core/error.h"
#include "tetstream/core/tet_split_template.h"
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
    /// Breadth-first (breadth_first.h): elements left unsplit at the memory
    /// budget and refined depth-first, and the most elements a unit's tree
    /// held.
    std::uint64_t depth_first_elements = 0;
    std::uint32_t max_elements = 0;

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
        depth_first_elements += o.depth_first_elements;
        max_elements = std::max(max_elements, o.max_elements);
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

}  // namespace tetstream
