// tetstream — work blocks: the units a refinement is divided into.
//
// Block j of an input chunk holds the chunk's tetrahedra [256 j, 256 j + 256)
// (its last block may hold fewer). The blocks of a file are numbered in chunk
// order, 0 to count() - 1, from the chunk index alone: no payload is read.
//
// The refine pipeline (refine_stream.h) starts a new piece at every block and
// numbers each piece by its block and its place in the block
// (piece_sequence). A piece therefore depends on its block alone, not on
// where the refinement started or what else it refined: any partition of the
// blocks among runs, shards or ranks writes the same pieces, and their
// content digests add up to the single run's (docs/format.md, content
// digest). Blocks are small enough to balance shards of an adaptive
// refinement, whose work gathers where the criterion is, and large enough
// that a piece's vertices are mostly shared inside it.
//
// Thread safety: a WorkBlocks is immutable after construction.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "tetstream/stream/tets_file.h"

namespace tetstream {

inline constexpr std::uint64_t kWorkBlockTets = 256;

/// Items [first, end) of share i of n of a sequence with these weights
/// (a dataset's units by their cost, a file's chunks by their leaves, a
/// .pvtu's pieces): contiguous, share j starting at the item boundary
/// nearest to j/n of the total weight, so that the shares are equal up to
/// one item (items are never split; a share may be empty). Throws
/// SettingError unless i < n.
std::pair<std::size_t, std::size_t> contiguous_share(const std::vector<std::uint64_t>& weights, std::uint64_t i,
                                                     std::uint64_t n);

/// The number of work blocks of a chunk of `tets` tetrahedra.
constexpr std::uint64_t blocks_of(std::uint64_t tets) {
    return (tets + kWorkBlockTets - 1) / kWorkBlockTets;
}

/// The sequence number of piece `piece` of block `block_in_chunk` (both from
/// 0): blocks in the high 32 bits (a chunk has fewer than 2^20 blocks,
/// kMaxChunkTets), pieces in the low (a piece holds at least one leaf of the
/// 256 input tetrahedra and at least 64 KiB: 2^32 of them would be 256 TiB).
constexpr std::uint64_t piece_sequence(std::uint64_t block_in_chunk, std::uint64_t piece) {
    return block_in_chunk << 32 | piece;
}

/// A half-open range of work blocks, numbered over the whole file.
struct BlockRange {
    std::uint64_t first = 0;
    std::uint64_t end = ~std::uint64_t(0);  ///< clipped to the file's block count
};

/// The block numbering of an input file, from its chunk index.
class WorkBlocks {
public:
    explicit WorkBlocks(const std::vector<ChunkEntry>& index);

    std::uint64_t count() const { return starts_.back(); }
    std::uint64_t chunk_count() const { return starts_.size() - 1; }
    /// The number, over the file, of chunk c's first block.
    std::uint64_t first_of_chunk(std::uint64_t c) const { return starts_.at(c); }
    std::uint64_t blocks_in_chunk(std::uint64_t c) const { return starts_.at(c + 1) - starts_.at(c); }
    /// The chunk that holds block b; b < count().
    std::uint64_t chunk_of(std::uint64_t b) const;

private:
    std::vector<std::uint64_t> starts_;  ///< chunk c's blocks: [starts_[c], starts_[c + 1])
};

}  // namespace tetstream
