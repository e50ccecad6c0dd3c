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
//
// The engine's parts live apart (OpenVDB's tools/ layout): the edge rules,
// settings, counters and capacities in refine_limits.h; in detail/ the
// dispatch tables (split_dispatch.h), the split decisions
// (edge_decider.h), the stack, pool and frames (refiner_state.h), the
// split step (split_step.h) and the traversals (depth_first.h).
#pragma once

#include <array>
#include <cstdint>

#include "tetstream/core/criterion.h"
#include "tetstream/core/detail/refiner_state.h"
#include "tetstream/core/refine_limits.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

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
    /// given; input_faces is set here (corner i lies on all faces but i,
    /// input_corner_faces) and,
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

    /// Refines an element of a refinement already under way below some
    /// input (one that the breadth-first traversal left unsplit past its
    /// memory budget, breadth_first.h), to the leaves and in the order the
    /// depth-first traversal of its input gives it: the corners keep their
    /// input_faces and samples, and no input is counted.
    template <EdgeCriterion Criterion, TetLeafSink Sink>
    void refine_element(const std::array<const Vertex*, 4>& corners, Criterion& criterion, Sink& sink) {
        refine_from<false, false>(corners, criterion, sink);
    }

private:
    template <bool kSampleCorners, bool kInput = true, class Criterion, class Sink>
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

}  // namespace tetstream

#include "tetstream/core/detail/depth_first.h"
