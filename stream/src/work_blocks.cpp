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
    std::vector<long double> before(weights.size() + 1, 0);  // weight of items [0, k)
    for (std::size_t k = 0; k < weights.size(); ++k)
        before[k + 1] = before[k] + static_cast<long double>(weights[k]);
    // Share j starts at the item boundary nearest to j / n of the weight.
    const auto start = [&](std::uint64_t j) -> std::size_t {
        if (j == 0) return 0;
        if (j == n) return weights.size();
        const long double target = before.back() * static_cast<long double>(j) / static_cast<long double>(n);
        const auto at = std::lower_bound(before.begin(), before.end(), target);
        auto k = static_cast<std::size_t>(at - before.begin());
        if (k > 0 && (k == before.size() || target - before[k - 1] < before[k] - target)) --k;
        return k;
    };
    const std::size_t first = start(i);
    return {first, std::max(first, start(i + 1))};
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
