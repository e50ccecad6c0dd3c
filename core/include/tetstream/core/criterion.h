// tetstream — what the engine asks of a split criterion and a leaf sink.
//
// The engine (refine.h) is a template over both: the criterion is inlined
// into the refinement loop, never called through a virtual function or a
// std::function.
//
// An EdgeCriterion decides whether an edge is split. It is called with the
// edge's two endpoints, in canonical order (a.key < b.key) unless it declares
// kSymmetric (below), and nothing else;
// its answer must be a pure function of those two vertices (positions, keys,
// levels, attributes), computed the same way every time, because the same
// edge is decided again in every tetrahedron that contains it and all of them
// must agree. Compute the midpoint with midpoint_position() and lengths with
// squared_length(): they are the canonical computations.
//
// A SamplingCriterion also fills vertex attributes (field values) once per
// vertex, for the input corners and each midpoint as it is created, so that
// the decision can read values at the endpoints instead of sampling them on
// every edge. sample() must likewise be a pure function of the vertex.
//
// Example, splitting every edge longer than h:
//
//     struct LongerThan {
//         double h2;  // h squared
//         bool operator()(const tetstream::Vertex& a, const tetstream::Vertex& b) const {
//             return tetstream::squared_length(a, b) > h2;
//         }
//     };
//     static_assert(tetstream::EdgeCriterion<LongerThan>);
//
// A criterion whose call costs less than a lookup in the engine's edge
// decision cache (RefineLimits::edge_cache_bits) says so:
//
//     static constexpr bool kCheaperThanEdgeCache = true;
//
// and the engine then calls it on every open edge and never caches its
// answers. A few arithmetic operations, even with a square root, cost less
// than a probe whose hit or miss no branch predictor can learn (the analytic
// sphere: 5-7 % faster without the cache, docs/benchmarks.md); a criterion
// that samples a grid does not (the same workload from a level set: 12-28 %
// slower without).
//
// A criterion whose answer is the same, bit for bit, with its two arguments
// swapped says so:
//
//     static constexpr bool kSymmetric = true;
//
// and the engine skips putting the endpoints in canonical order before the
// call. Declare it only for a criterion built from symmetric operations:
// midpoint_position, squared_length (b - a and a - b differ only in sign, so
// their squares are equal), and per-endpoint tests combined symmetrically.
// A wrong declaration breaks conformity; tests/core_refine.cpp checks the
// built-in sphere's.
//
// A criterion that is symmetric, cheaper than the cache and can decide two
// edges at once (in the two lanes of an SSE2 register, say) provides
//
//     unsigned decide_pair(const Vertex& a0, const Vertex& b0,
//                          const Vertex& a1, const Vertex& b1) const;
//
// whose bit 0 must be (*this)(a0, b0) and bit 1 (*this)(a1, b1), bit for
// bit, whatever the edges (edge_order.h has the canonical computations in
// lanes: position_lanes, squared_length_lanes). The engine then decides every new edge with it,
// two at a time and without a branch, and applies its edge rules to the
// answers afterwards with bit operations: for a criterion this cheap, asking
// about edges the rules close anyway costs less than the branches that would
// skip them (the analytic sphere: docs/benchmarks.md). tests/core_refine.cpp
// checks the built-in sphere's pairs against its single calls.
//
// A sampling criterion whose decision samples the midpoint anyway (a grid's
// value there, say) can hand that value to the engine instead of sampling
// the midpoint again when it is created:
//
//     bool decide(const Vertex& a, const Vertex& b, double& kept);
//     void sample_midpoint(Vertex& m, double kept);
//
// decide() answers as operator() does and sets `kept`, the engine stores it
// with the decision in its edge cache, and the midpoint of an edge that
// splits is filled by sample_midpoint(m, kept) with the value kept for that
// edge, here or in any tetrahedron before whose decision is still cached.
// A NaN `kept` means "no value": sample_midpoint must then sample as
// sample() does (the engine passes NaN for an edge split by a length rule
// without asking the criterion). Only for a criterion that is not cheaper
// than the cache. A midpoint is then sampled once per cached edge, with one
// lookup, where a criterion's own cache of samples would cost a second
// (a grid's surface test: docs/benchmarks.md).
//
// A criterion that can sometimes tell at once that it splits none of a
// tetrahedron's six edges (a grid of one value all around it, say) provides
//
//     bool splits_no_edge(const Vertex& c0, const Vertex& c1,
//                         const Vertex& c2, const Vertex& c3);
//
// which may answer true only if (*this)(a, b) is false for each of the six
// edges (a, b) of the tetrahedron (c0, c1, c2, c3), as those calls would
// answer. The engine asks it once per input tetrahedron, before deciding
// its edges, and on true applies only its edge rules to them (a maximum
// length can still split one): most of an input far from a surface then
// costs neither the six cache probes nor their samples (docs/benchmarks.md).
// Answering false is always correct; the test should cost a fraction of six
// probes.
//
// The level limit is not a criterion's business: the engine applies it as an
// edge rule (RefineLimits::max_level) before calling the criterion.
//
// Thread safety: the engine calls a criterion from the thread running it
// only; give each thread its own criterion object if it has mutable state
// (an OpenVDB accessor, say).
#pragma once

#include <concepts>
#include <type_traits>

#include "tetstream/core/edge_order.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

template <class C>
concept EdgeCriterion = requires(C& c, const Vertex& a, const Vertex& b) {
    { c(a, b) } -> std::convertible_to<bool>;
};

/// The criterion declares kSymmetric = true (see above).
template <class C>
concept SymmetricCriterion = requires {
    requires std::remove_cvref_t<C>::kSymmetric;
};

/// The criterion declares kCheaperThanEdgeCache = true (see above).
template <class C>
concept CheaperThanEdgeCache = requires {
    requires std::remove_cvref_t<C>::kCheaperThanEdgeCache;
};

/// The criterion decides two edges at once (decide_pair, see above); only
/// for a symmetric criterion cheaper than the edge cache.
template <class C>
concept PairDecidingCriterion = SymmetricCriterion<C> && CheaperThanEdgeCache<C> &&
    requires(const C& c, const Vertex& v) {
    { c.decide_pair(v, v, v, v) } -> std::convertible_to<unsigned>;
};

template <class C>
concept SamplingCriterion = EdgeCriterion<C> && requires(C& c, Vertex& v) {
    c.sample(v);
};

/// The criterion keeps a value per edge for its midpoint (decide and
/// sample_midpoint, see above); only for one not cheaper than the cache.
template <class C>
concept EdgeValueCriterion =
    SamplingCriterion<C> && !CheaperThanEdgeCache<C> && requires(C & c, const Vertex& a, Vertex& m, double& kept) {
    { c.decide(a, a, kept) } -> std::convertible_to<bool>;
    c.sample_midpoint(m, kept);
};

/// The criterion can settle a whole tetrahedron (splits_no_edge, see above).
template <class C>
concept TetrahedronSettlingCriterion = EdgeCriterion<C> && requires(C& c, const Vertex& v) {
    { c.splits_no_edge(v, v, v, v) } -> std::convertible_to<bool>;
};

/// A sink receives each leaf tetrahedron, positively oriented. The vertex
/// references are valid only during the call.
template <class S>
concept TetLeafSink = requires(S& s, const Vertex& v) {
    s(v, v, v, v);
};

/// A sink receives each leaf triangle, oriented like its input triangle.
template <class S>
concept TriLeafSink = requires(S& s, const Vertex& v) {
    s(v, v, v);
};

/// Midpoint position of edge (a, b) exactly as make_midpoint computes it.
/// Symmetric bit for bit: IEEE addition is commutative.
inline Vec3 midpoint_position(const Vertex& a, const Vertex& b) {
    return {0.5 * (a.position[0] + b.position[0]), 0.5 * (a.position[1] + b.position[1]),
            0.5 * (a.position[2] + b.position[2])};
}

/// Splits every edge (up to the level limit): uniform refinement.
struct SplitAll {
    static constexpr bool kCheaperThanEdgeCache = true;
    bool operator()(const Vertex&, const Vertex&) const { return true; }
};

/// Splits edges longer than a length.
struct SplitLongerThan {
    static constexpr bool kCheaperThanEdgeCache = true;
    double squared_limit;
    explicit SplitLongerThan(double length) : squared_limit(length * length) {}
    bool operator()(const Vertex& a, const Vertex& b) const { return squared_length(a, b) > squared_limit; }
};

/// Counts leaves; the cheapest sink, for benchmarks.
struct CountingTetSink {
    std::uint64_t leaves = 0;
    void operator()(const Vertex&, const Vertex&, const Vertex&, const Vertex&) { ++leaves; }
};

}  // namespace tetstream
