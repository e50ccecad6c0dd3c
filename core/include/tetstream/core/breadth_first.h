// tetstream — breadth-first refinement of a batch of tetrahedra.
//
// Ruprecht & Müller, "A Scheme for Edge-based Adaptive Tetrahedron
// Subdivision" (1998), §2, give the scheme two traversals: depth-first, one
// tetrahedron to its leaves before the next (refine.h), and breadth-first,
// every element of a level split before the next level, with the edges kept
// in a table so that each is decided once. This is the second, over a work
// unit (a batch of input tetrahedra of one indexed mesh, such as a work
// block of a chunk):
//
//   1. each input's six edges are decided, its root element made;
//   2. level by level, each element that splits is split by its template
//      (the same choice of template as the depth-first engine's:
//      split_dispatch.h); the template's new edges are looked up in the
//      unit's edge table, and only an edge not yet there is given to the
//      edge rules and the criterion, then entered with its decision and its
//      midpoint (sampled once);
//   3. the leaves go to the sink, input by input, in exactly the order the
//      depth-first traversal emits them: the tree is walked as that
//      traversal's stack would walk it (a split's leaf children, last
//      first, then its split children, first first).
//
// Same leaves, same order, same vertices as TetRefiner on the same inputs,
// bit for bit, for any edge criterion (every decision is a function of the
// edge alone, docs/algorithm.md): a file refined either way has the same
// bytes and digest. What differs is the work: an edge shared by elements of
// several inputs of the unit, at any level, reaches the criterion once,
// where the depth-first engine asks its cache, which forgets (the counters'
// evaluations; RefineCounters::decisions counts each distinct edge once).
//
// Memory: the unit's tree is kept until its leaves are emitted, so it is
// bounded by the settings, not by the refinement: at most
// `max_elements` elements (52 bytes each) and as many vertices (80 bytes),
// and an edge table that grows to at most 4 max_elements slots (24 bytes)
// as edges enter it. When the next split would pass a bound, the elements
// still to split are left as they are and refined depth-first
// (TetRefiner::refine_element) when the walk reaches them: the same leaves
// in the same order, in the depth-first engine's bounded stack
// (RefineCounters::depth_first_elements counts them). One input that
// explodes into 10^9 leaves is refined breadth-first to the budget, then
// depth-first below it.
//
// Thread safety: a refiner owns mutable buffers; use one per thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "tetstream/core/criterion.h"
#include "tetstream/core/refine.h"
#include "tetstream/core/refine_limits.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

/// The two traversals of the paper's §2: the same leaves, other work.
enum class Traversal : std::uint8_t {
    depth_first,    ///< TetRefiner: one input at a time, memory by its depth
    breadth_first,  ///< BreadthFirstRefiner: a unit level by level, each distinct edge decided once
};

/// "depth-first" or "breadth-first".
const char* traversal_name(Traversal t);

/// The range of BreadthFirstSettings::max_elements.
inline constexpr std::uint32_t kMinBreadthFirstElements = 64;
inline constexpr std::uint32_t kMaxBreadthFirstElements = 1u << 26;

struct BreadthFirstSettings {
    /// Most elements (and vertices) of a unit's tree; past it the rest is
    /// refined depth-first. In [kMinBreadthFirstElements,
    /// kMaxBreadthFirstElements].
    std::uint32_t max_elements = 1u << 18;
};

/// Thrown by BreadthFirstRefiner::refine for an input it cannot refine
/// (inverted or degenerate): `input` is its place in the batch.
class BatchInputError : public RefineError {
public:
    BatchInputError(std::size_t input, const std::string& what) : RefineError(what), input_(input) {}
    std::size_t input() const { return input_; }

private:
    std::size_t input_;
};

/// Refines batches of tetrahedra breadth-first (see above). Reuse one
/// object for many batches: its buffers grow to the budget once.
class BreadthFirstRefiner {
public:
    /// Throws RefineError for limits or settings out of range.
    explicit BreadthFirstRefiner(RefineLimits limits = {}, BreadthFirstSettings settings = {});

    /// Refines the `count` tetrahedra (vertices[corners(i)[0]], ...,
    /// vertices[corners(i)[3]]), i < count, of an indexed mesh whose
    /// vertices the caller has sampled (CornersSampled, refine.h), and sends
    /// their leaves to `sink` in TetRefiner's order: before the leaves of
    /// input i, input_start(i) is called. `corners(i)` returns the four
    /// vertex indices of input i (a const std::array<std::uint32_t, 4>&),
    /// each positively oriented. Throws BatchInputError, before any leaf of
    /// the batch is sent, if an input is not; an exception from the sink or
    /// the criterion ends the batch where it was thrown. A batch larger
    /// than a sixteenth of the budget's roots is refined in groups of
    /// inputs, one after the other (the same leaves).
    template <EdgeCriterion Criterion, TetLeafSink Sink, class Corners, class InputStart>
    void refine(const Vertex* vertices, std::size_t count, Corners&& corners, Criterion& criterion, Sink& sink,
                InputStart&& input_start, CornersSampled);

    /// What this refiner did, summed over calls until reset: the
    /// breadth-first work and the depth-first work below the budget.
    RefineCounters counters() const;
    void reset_counters();
    const RefineLimits& limits() const { return limits_; }
    const BreadthFirstSettings& settings() const { return settings_; }

    /// An element of a unit's tree: vertex indices of its corners, then of
    /// the midpoints of its edges that split (valid where `mask` has the
    /// edge's bit); a split element's children follow one another from
    /// `first_child`.
    struct Element {
        std::array<std::uint32_t, 10> at;
        std::uint32_t first_child;
        std::uint32_t input;    ///< its input's place in the batch
        std::uint8_t mask;      ///< its split pattern; 0: a leaf
        std::uint8_t children;  ///< 0: not split here (a leaf, or left to the depth-first engine)
    };
    /// An edge table slot: the edge's symmetric tag (EdgeDecisionCache's,
    /// decision in t1's low bit), the midpoint's vertex (made and sampled
    /// when the edge entered, so no value kept for it is needed later) and
    /// the input it was made for (its input_faces are that input's).
    /// `input` 0 marks an empty slot.
    struct EdgeSlot {
        std::uint64_t t0, t1;
        std::uint32_t vertex;
        std::uint32_t input;  ///< batch input + 1
    };

private:
    template <class Criterion>
    friend struct BreadthFirstSplit;

    template <class Criterion, class Corners>
    void make_roots(const Vertex* vertices, std::size_t first, std::size_t count, Corners& corners,
                    Criterion& criterion, detail::EdgeDecider<Criterion>& decide);
    template <class Criterion>
    void split_levels(Criterion& criterion, detail::EdgeDecider<Criterion>& decide);
    template <class Criterion, class Sink, class InputStart>
    void emit_leaves(std::size_t first, std::size_t count, Criterion& criterion, Sink& sink, InputStart& input_start);

    /// The decision on edge (a, b) of the group's input `input` and, if it
    /// splits, in `midpoint` the index of its midpoint's vertex for that
    /// input: the table's, else the rules' and the criterion's, unless
    /// `split_by_rules` says the rules alone split it (a settled input's).
    template <class Criterion>
    bool edge(const Vertex& a, const Vertex& b, std::uint32_t input, bool split_by_rules, Criterion& criterion,
              detail::EdgeDecider<Criterion>& decide, std::uint32_t& midpoint);
    /// The slot of the edge tagged (t0, t1), or the empty slot where it goes.
    EdgeSlot& slot_of(std::uint64_t t0, std::uint64_t t1);
    void note_slot_used(const EdgeSlot& s);
    /// Starts loading the first slot edge (a, b) probes.
    void prefetch_slot(const Vertex& a, const Vertex& b) const {
        const std::uint64_t t0 = a.key.lo ^ b.key.lo;
        __builtin_prefetch(&table_[slot_hash(t0) & table_mask_]);
    }
    static std::uint64_t slot_hash(std::uint64_t t0) { return t0 ^ (t0 >> 29); }
    /// Grows the table if `slots` more would fill it past half; false if
    /// it may not grow so far.
    bool make_room_in_table(std::uint64_t slots);
    /// make_room_in_table for a split, and room for its vertices and
    /// children in the budget; false: the rest of the unit goes depth-first.
    bool make_room_for_split();
    void grow_table(std::uint64_t slots);
    void start_unit();
    /// The unit's peak and midpoints into the counters.
    void note_unit(std::size_t inputs);
    std::uint32_t add_vertex(const Vertex& v);

    struct FreeDeleter {
        void operator()(EdgeSlot* p) const { std::free(p); }
    };

    RefineLimits limits_;
    BreadthFirstSettings settings_;
    TetRefiner depth_first_;
    detail::EdgeDecisionCache no_cache_{0};
    std::vector<Vertex> vertices_;   ///< reserved to the budget: addresses stay put during a unit
    std::vector<Element> elements_;  ///< reserved to the budget
    std::vector<std::uint32_t> walk_;
    std::unique_ptr<EdgeSlot[], FreeDeleter> table_;  ///< calloc'ed: zero is empty
    std::uint64_t table_mask_ = 0;                    ///< slots - 1; 0 before the first unit
    std::vector<std::uint64_t> used_slots_;           ///< the unit's slots, cleared after it
    std::uint64_t table_cap_ = 0;                     ///< most slots the table may grow to
    RefineCounters counters_;
};

}  // namespace tetstream

#include "tetstream/core/detail/breadth_first_impl.h"
