// tetstream — one split of a tetrahedron in the depth-first traversal
// (depth_first.h): decide the template's new edges once for all children,
// create the midpoints of those that split, send the children that split no
// further to the sink and push the others.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>

#include "tetstream/core/criterion.h"
#include "tetstream/core/detail/edge_decider.h"
#include "tetstream/core/detail/refiner_state.h"
#include "tetstream/core/detail/split_dispatch.h"
#include "tetstream/core/tet_templates.h"
#include "tetstream/core/vertex.h"

namespace tetstream::detail {

/// Creates the midpoint of (a, b) at m and samples it, from the value kept
/// for the edge if the criterion keeps one.
template <class Criterion>
inline void emit_midpoint(const Vertex& a, const Vertex& b, Vertex& m, Criterion& criterion,
                          [[maybe_unused]] const double& kept) {
    make_midpoint(a, b, m);
    if constexpr (EdgeDecider<Criterion>::kKeepsValues)
        criterion.sample_midpoint(m, kept);
    else if constexpr (SamplingCriterion<Criterion>)
        criterion.sample(m);
}

/// The split step and the state of one depth-first refinement it moves:
/// pool and stack heights and the counters. An object local to the
/// traversal whose address never escapes (apply is inlined), so the
/// compiler keeps its fields in registers as it would locals; a refiner's
/// own members it could not, across the stores into vertices.
template <class Criterion, class Sink>
struct TetSplitStep {
    Vertex* const pool;
    TetFrame* const stack;
    const std::uint32_t pool_capacity, stack_capacity, max_level;
    EdgeDecider<Criterion>& decide;
    Criterion& criterion;
    Sink& sink;
    std::uint32_t top;  ///< pool height
    std::uint32_t sp;   ///< stack height
    std::uint64_t leaves = 0, midpoints = 0;
    /// The current split's new midpoints, 32 entries indexed like
    /// child_edge (kParentEdge, 31, included). Entries of edges that do not
    /// split are stale or null but never read: a child's mask has no bit
    /// for them. The traversal's own array, cleared once, not per split
    /// (a member array indexed at run time would keep the whole object in
    /// memory).
    const Vertex** new_mid;
    std::uint32_t max_stack = 1, max_pool = 0, max_depth = 0;

    /// Splits `frame` by template `index`. kNewEdges and kChildren are the
    /// template's counts when known at compile time (dispatch_split), 0
    /// otherwise; the loops then unroll. new_edges lists the new edges'
    /// endpoints as local points, in the template's order.
    template <int kNewEdges, int kChildren, class EdgeList>
    [[gnu::always_inline]] inline void apply(const TetFrame& frame, int index, const EdgeList& new_edges) {
        const Vertex* const* at = frame.at.data();
        const TetSplitTemplate& t = kTetTemplates[index];
        const int new_edge_count = kNewEdges ? kNewEdges : t.new_edge_count;
        const int child_count = kChildren ? kChildren : t.child_count;
        top = frame.pool_mark;
        if (top + new_edge_count > pool_capacity) throw_capacity("vertex pool", pool_capacity);  // excluded by the bound
        // The new edges' endpoints are the corners and midpoints one level above.
        const std::uint32_t corner_level =
            std::max(std::max(at[0]->level, at[1]->level), std::max(at[2]->level, at[3]->level));
        const std::uint32_t decided = decide(at, new_edges, new_edge_count, corner_level + 1 < max_level);
        const std::uint64_t child_masks = emit_midpoints(at, index, new_edges, decided);
        midpoints += top - frame.pool_mark;
        if (sp + child_count > stack_capacity) throw_capacity("stack", stack_capacity);  // excluded by the bound
        const std::uint16_t depth = static_cast<std::uint16_t>(frame.depth + 1);
        for (int c = child_count - 1; c >= 0; --c)
            place_child(at, t, c, static_cast<std::uint8_t>(child_masks >> (8 * c)), depth);
        max_stack = std::max(max_stack, sp + 1);
        max_pool = std::max(max_pool, top);
        max_depth = std::max<std::uint32_t>(max_depth, depth);
    }

    /// apply with the template's own list of new edges.
    template <int kNewEdges, int kChildren>
    [[gnu::always_inline]] inline void apply_template(const TetFrame& frame, int index) {
        apply<kNewEdges, kChildren>(frame, index, kTetTemplates[index].new_edges);
    }

private:
    /// The midpoints of the new edges that split (bits of `decided`), and
    /// the children's split masks, one byte each.
    template <class EdgeList>
    [[gnu::always_inline]] inline std::uint64_t emit_midpoints(const Vertex* const* at, int index,
                                                               const EdgeList& new_edges, std::uint32_t decided) {
        const auto& mask_bits = kTetChildMaskBits[index];
        std::uint64_t child_masks = 0;
        for (std::uint32_t rest = decided; rest != 0; rest &= rest - 1) {
            const int i = std::countr_zero(rest);
            emit_midpoint(*at[new_edges[i][0]], *at[new_edges[i][1]], pool[top], criterion, decide.kept[i]);
            new_mid[i] = &pool[top++];
            child_masks |= mask_bits[i];
        }
        return child_masks;
    }

    /// Child c of template t: a leaf to the sink, or a frame pushed.
    [[gnu::always_inline]] inline void place_child(const Vertex* const* at, const TetSplitTemplate& t, int c,
                                                   std::uint8_t mask, std::uint16_t depth) {
        const auto& corner = t.children[c];
        if (mask == 0) {
            sink(*at[corner[0]], *at[corner[1]], *at[corner[2]], *at[corner[3]]);
            ++leaves;
            return;
        }
        const auto& edge = t.child_edge[c];
        TetFrame& child = stack[sp++];
        for (int k = 0; k < 4; ++k)
            child.at[k] = at[corner[k]];
        for (int k = 0; k < 6; ++k)
            child.at[4 + k] = new_mid[edge[k]];
        child.mask = mask;
        child.pool_mark = static_cast<std::uint16_t>(top);
        child.depth = depth;
    }
};

}  // namespace tetstream::detail
