// tetstream — the depth-first traversals of TetRefiner and TriRefiner
// (refine.h, which includes this file last; not to be included alone). An
// input's root frame is decided (a settling criterion first), then frames
// are popped from the explicit stack and split (split_step.h, by the
// template dispatch_split picks) until none is left.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>

#include "tetstream/core/detail/split_step.h"

namespace tetstream {

template <bool kSampleCorners, bool kInput, class Criterion, class Sink>
void TetRefiner::refine_from(const std::array<const Vertex*, 4>& corners, Criterion& criterion, Sink& sink) {
    Vertex* const pool = pool_.get();
    for (int i = 0; i < 4; ++i) {
        pool[i] = *corners[i];
        if constexpr (kInput) pool[i].input_faces = input_corner_faces(i);
        if constexpr (kSampleCorners && SamplingCriterion<Criterion>) criterion.sample(pool[i]);
    }
    if (!(orient3d(pool[0].position, pool[1].position, pool[2].position, pool[3].position) > 0.0))
        throw RefineError(detail::kNotPositiveTetrahedron);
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
        counters_.inputs += kInput;
        ++counters_.leaves;
        counters_.decisions += decide.decisions;
        counters_.evaluations += decide.evaluations;
        counters_.cache_hits += decide.cache_hits;
        counters_.settled += kInput ? settled : 0;
        counters_.max_stack = std::max<std::uint32_t>(counters_.max_stack, 1);
        counters_.max_pool = std::max<std::uint32_t>(counters_.max_pool, 4);
        return;
    }
    root.pool_mark = static_cast<std::uint16_t>(top);
    stack_[0] = root;
    std::array<const Vertex*, 32> new_mid{};
    detail::TetSplitStep<Criterion, Sink> step{pool,      stack_.get(), pool_capacity_, stack_capacity_,
                                               limits_.max_level, decide, criterion, sink, top, 1, 0, 0,
                                               new_mid.data()};
    step.midpoints = top - 4;
    step.max_pool = top;
    std::uint64_t splits = 0;
    while (step.sp != 0) {
        const detail::TetFrame frame = detail::pop_frame(step.stack[--step.sp]);
        ++splits;
        detail::dispatch_split(frame, limits_.octahedron_diagonal, step);
    }
    counters_.merge({kInput, step.leaves, splits, decide.decisions, decide.evaluations, decide.cache_hits,
                     kInput ? settled : 0, step.midpoints, step.max_depth, step.max_stack, step.max_pool, 0, 0});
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
        counters_.merge({1, 1, 0, decide.decisions, decide.evaluations, decide.cache_hits, 0, 0, 0, 1, 3, 0, 0});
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
        if (top + plan.new_edge_count > pool_capacity_) detail::throw_capacity("vertex pool", pool_capacity_);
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

        if (sp + plan.split.child_count > stack_capacity_) detail::throw_capacity("stack", stack_capacity_);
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
                     max_depth, max_stack, max_pool, 0, 0});
}

}  // namespace tetstream
