// tetstream — what a depth-first refiner owns: the frames of its explicit
// stack, the stack and the vertex pool of capacities fixed by the depth
// bound (refine.h), the decision cache, the limits and the counters.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "tetstream/core/detail/edge_decider.h"
#include "tetstream/core/refine_limits.h"
#include "tetstream/core/vertex.h"

namespace tetstream::detail {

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

/// What either traversal says of an input it refuses (orient3d <= 0).
inline constexpr const char* kNotPositiveTetrahedron = "tetrahedron is inverted or degenerate (orientation <= 0)";

[[noreturn]] inline void throw_capacity(const char* what, std::uint32_t capacity) {
    throw RefineError(std::string("refinement ") + what + " capacity " + std::to_string(capacity) + " exceeded");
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

    RefineLimits limits_;
    std::uint32_t stack_capacity_;
    std::uint32_t pool_capacity_;
    std::unique_ptr<Frame[]> stack_;
    std::unique_ptr<Vertex[]> pool_;
    EdgeDecisionCache cache_;
    RefineCounters counters_;
};

}  // namespace tetstream::detail
