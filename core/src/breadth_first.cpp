// tetstream — the breadth-first refiner's edge table and buffers; the
// traversal itself is in detail/breadth_first_impl.h.
#include "tetstream/core/breadth_first.h"

#include <bit>
#include <new>

namespace tetstream {
namespace {

/// A split adds at most this many vertices, children and table slots.
constexpr std::uint32_t kSplitVertices = kMaxNewEdges, kSplitChildren = 8, kSplitSlots = kMaxNewEdges;
/// The table starts at this many slots and doubles, kept at most half full.
constexpr std::uint64_t kFirstTableSlots = 1u << 12;

}  // namespace

const char* traversal_name(Traversal t) {
    return t == Traversal::breadth_first ? "breadth-first" : "depth-first";
}

BreadthFirstRefiner::BreadthFirstRefiner(RefineLimits limits, BreadthFirstSettings settings)
    : limits_(limits), settings_(settings), depth_first_(limits) {
    if (settings.max_elements < kMinBreadthFirstElements || settings.max_elements > kMaxBreadthFirstElements)
        throw RefineError("breadth-first max_elements " + std::to_string(settings.max_elements) + " is outside [" +
                          std::to_string(kMinBreadthFirstElements) + ", " + std::to_string(kMaxBreadthFirstElements) +
                          "]");
    // Reserved once, touched only as used: the tree's addresses stay put
    // while a unit is split.
    vertices_.reserve(settings.max_elements);
    elements_.reserve(settings.max_elements);
    table_cap_ = std::bit_ceil(std::uint64_t(4) * settings.max_elements);
}

RefineCounters BreadthFirstRefiner::counters() const {
    RefineCounters c = counters_;
    c.merge(depth_first_.counters());
    return c;
}

void BreadthFirstRefiner::reset_counters() {
    counters_ = {};
    depth_first_.reset_counters();
}

void BreadthFirstRefiner::grow_table(std::uint64_t slots) {
    std::unique_ptr<EdgeSlot[], FreeDeleter> old = std::move(table_);
    table_.reset(static_cast<EdgeSlot*>(std::calloc(slots, sizeof(EdgeSlot))));
    if (!table_) throw std::bad_alloc();
    table_mask_ = slots - 1;
    std::vector<std::uint64_t> used;
    used.swap(used_slots_);
    for (const std::uint64_t i : used) {
        const EdgeSlot& s = old[i];
        EdgeSlot& to = slot_of(s.t0, s.t1);
        to = s;
        note_slot_used(to);
    }
}

void BreadthFirstRefiner::note_slot_used(const EdgeSlot& s) {
    used_slots_.push_back(static_cast<std::uint64_t>(&s - table_.get()));
}

bool BreadthFirstRefiner::make_room_in_table(std::uint64_t slots) {
    const std::uint64_t needed = used_slots_.size() + slots;
    if (2 * needed <= table_mask_ + 1) return true;
    if (2 * (table_mask_ + 1) > table_cap_) return false;
    grow_table(2 * (table_mask_ + 1));
    return true;
}

bool BreadthFirstRefiner::make_room_for_split() {
    return elements_.size() + kSplitChildren <= settings_.max_elements &&
           vertices_.size() + kSplitVertices <= settings_.max_elements && make_room_in_table(kSplitSlots);
}

void BreadthFirstRefiner::start_unit() {
    if (!table_) grow_table(std::min(kFirstTableSlots, table_cap_));
    for (const std::uint64_t i : used_slots_)
        table_[i] = EdgeSlot{};
    used_slots_.clear();
    vertices_.clear();
    elements_.clear();
}

void BreadthFirstRefiner::note_unit(std::size_t inputs) {
    counters_.max_elements = std::max(counters_.max_elements, static_cast<std::uint32_t>(elements_.size()));
    counters_.midpoints += vertices_.size() - 4 * inputs;
}

std::uint32_t BreadthFirstRefiner::add_vertex(const Vertex& v) {
    vertices_.push_back(v);
    return static_cast<std::uint32_t>(vertices_.size() - 1);
}

}  // namespace tetstream
