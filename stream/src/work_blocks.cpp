// tetstream — work blocks; see work_blocks.h.
#include "tetstream/stream/work_blocks.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace tetstream {

std::pair<std::size_t, std::size_t> contiguous_share(const std::vector<std::uint64_t>& weights, std::uint64_t i,
                                                     std::uint64_t n) {
    if (n == 0 || i >= n)
        throw SettingError("share " + std::to_string(i) + " of " + std::to_string(n) + " does not exist");
    unsigned __int128 total = 0;
    for (std::uint64_t w : weights)
        total += w;
    const auto start = [&](std::uint64_t j) -> std::size_t {
        if (j == 0) return 0;
        if (j == n) return weights.size();
        unsigned __int128 before = 0;
        std::size_t k = 0;
        while (k < weights.size() && before * n < total * j)
            before += weights[k++];
        return k;
    };
    return {start(i), start(i + 1)};
}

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
