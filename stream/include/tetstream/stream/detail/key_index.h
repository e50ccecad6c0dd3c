// tetstream — a flat table of indices by vertex key, first seen first:
// refine-surface interns a block's points by it, the iso-surface a chunk's
// cut edges. Linear probes, at most half full: a node-based map costs an
// allocation and a cache miss a point. Thread safety: one per thread.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <vector>

#include "tetstream/core/vertex.h"

namespace tetstream::detail {

class KeyIndex {
public:
    /// The index of `key`, or `next` if it is new (then `fresh`).
    std::uint32_t find_or_add(const VertexKey& key, std::uint32_t next, bool& fresh) {
        if (2 * (used_ + 1) > slots_.size()) grow();
        Slot& s = probe(key);
        fresh = s.index == kEmpty;
        if (fresh) {
            s = {key, next};
            ++used_;
        }
        return s.index;
    }
    /// The index of `key`, which was added.
    std::uint32_t at(const VertexKey& key) { return probe(key).index; }
    /// Empties it, sized for as many keys as it held: the cost of a clear
    /// stays that of the last use, however large an earlier one was.
    void clear() {
        slots_.assign(std::max<std::size_t>(1024, std::bit_ceil(2 * used_ + 2)), Slot{});
        used_ = 0;
    }

private:
    static constexpr std::uint32_t kEmpty = ~std::uint32_t(0);
    struct Slot {
        VertexKey key;
        std::uint32_t index = kEmpty;
    };
    Slot& probe(const VertexKey& key) {
        const std::size_t mask = slots_.size() - 1;
        for (std::size_t i = key_hash(key) & mask;; i = (i + 1) & mask)
            if (slots_[i].index == kEmpty || slots_[i].key == key) return slots_[i];
    }
    void grow() {
        std::vector<Slot> old(2 * slots_.size());
        old.swap(slots_);
        for (const Slot& s : old)
            if (s.index != kEmpty) probe(s.key) = s;
    }
    std::vector<Slot> slots_ = std::vector<Slot>(1024);
    std::size_t used_ = 0;
};

}  // namespace tetstream::detail
