// tetstream — work blocks; see work_blocks.h.
#include "tetstream/stream/work_blocks.h"

#include <algorithm>
#include <stdexcept>

namespace tetstream {

WorkBlocks::WorkBlocks(const std::vector<ChunkEntry>& index) {
    starts_.reserve(index.size() + 1);
    starts_.push_back(0);
    for (const ChunkEntry& e : index)
        starts_.push_back(starts_.back() + blocks_of(e.tet_count));
}

std::uint64_t WorkBlocks::chunk_of(std::uint64_t b) const {
    if (b >= count()) throw std::out_of_range("WorkBlocks::chunk_of: block past the end");
    // The last chunk whose first block is at most b (chunks without
    // tetrahedra have no blocks and are never the answer).
    const auto after = std::upper_bound(starts_.begin(), starts_.end(), b);
    return static_cast<std::uint64_t>(after - starts_.begin()) - 1;
}

}  // namespace tetstream
