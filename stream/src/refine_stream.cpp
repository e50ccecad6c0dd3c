// tetstream — the non-template parts of refine_stream; see refine_stream.h.
#include "tetstream/stream/refine_stream.h"

#include <algorithm>
#include <cstdio>

#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/detail/physical_memory.h"

namespace tetstream::detail {

namespace {

std::string range_text(const BlockRange& r) {
    return std::to_string(r.first) + ":" + std::to_string(r.end);
}

SettingError outside_the_file(const BlockRange& r, const WorkBlocks& blocks, const std::string& input) {
    return SettingError(input + ": work block range " + range_text(r) + " is not within the file's " +
                        std::to_string(blocks.count()) + " blocks");
}

/// The block ranges to refine, within the chunks' blocks [lo, hi): the
/// settings' list, checked, or their single range (clipped).
std::vector<BlockRange> block_ranges(const StreamSettings& s, const WorkBlocks& blocks, std::uint64_t lo,
                                     std::uint64_t hi, const std::string& input) {
    std::vector<BlockRange> ranges;
    if (s.block_ranges.empty()) {
        if (s.blocks.first > s.blocks.end || (s.blocks.first > blocks.count() && s.blocks.first != s.blocks.end))
            throw outside_the_file(s.blocks, blocks, input);
        const std::uint64_t first = std::clamp(s.blocks.first, lo, hi);
        ranges.push_back({first, std::clamp(s.blocks.end, first, hi)});
        return ranges;
    }
    for (const BlockRange& r : s.block_ranges) {
        if (r.first >= r.end || r.end > blocks.count()) throw outside_the_file(r, blocks, input);
        if (!ranges.empty() && r.first < ranges.back().end)
            throw SettingError(input + ": work block ranges " + range_text(ranges.back()) + " and " + range_text(r) +
                               " overlap or are out of order");
        const BlockRange clipped{std::clamp(r.first, lo, hi), std::clamp(r.end, lo, hi)};
        if (clipped.first == clipped.end) continue;
        if (!ranges.empty() && ranges.back().end == clipped.first)
            ranges.back().end = clipped.end;  // adjacent: items may span both
        else
            ranges.push_back(clipped);
    }
    return ranges;
}

/// Items of at most `per_item` blocks of one chunk, in file order, over the
/// ranges; with `empty_chunks`, an item without blocks for each chunk of
/// [first_chunk, end_chunk) that has none (a whole run reads them all).
std::vector<StreamItem> stream_items(const std::vector<BlockRange>& ranges, const WorkBlocks& blocks,
                                     std::uint64_t per_item, bool empty_chunks, std::uint64_t first_chunk,
                                     std::uint64_t end_chunk) {
    std::vector<StreamItem> items;
    std::size_t r = 0;
    for (std::uint64_t c = first_chunk; c < end_chunk; ++c) {
        const std::uint64_t start = blocks.first_of_chunk(c), stop = blocks.first_of_chunk(c + 1);
        if (start == stop && empty_chunks) items.push_back({c, 0, 0, true});
        while (r < ranges.size() && ranges[r].end <= start)
            ++r;
        for (std::size_t k = r; k < ranges.size() && ranges[k].first < stop; ++k) {
            const std::uint64_t a = std::max(ranges[k].first, start), b = std::min(ranges[k].end, stop);
            for (std::uint64_t f = a; f < b; f += per_item)
                items.push_back({c, f - start, std::min(b, f + per_item) - start, false});
        }
        if (!items.empty() && items.back().chunk == c) items.back().last_of_chunk = true;
    }
    return items;
}

}  // namespace

std::vector<StreamItem> items_of_range(const BlockRange& r, const WorkBlocks& blocks, std::uint64_t per_item,
                                       const std::string& input) {
    if (r.first >= r.end || r.end > blocks.count()) throw outside_the_file(r, blocks, input);
    return stream_items({r}, blocks, std::max<std::uint64_t>(1, per_item), false, blocks.chunk_of(r.first),
                        blocks.chunk_of(r.end - 1) + 1);
}

StreamPlan plan_stream(const StreamSettings& s, const WorkBlocks& blocks, const std::string& input) {
    StreamPlan plan;
    const std::uint64_t input_chunks = blocks.chunk_count();
    const std::uint64_t first_chunk = s.chunks.first, end_chunk = std::min(s.chunks.end, input_chunks);
    if (first_chunk > end_chunk)
        throw SettingError(input + ": chunk range starts at " + std::to_string(first_chunk) + " but the file has " +
                           std::to_string(input_chunks) + " chunks");
    if (s.blocks_per_item == 0) throw SettingError("blocks per item must be at least 1");
    if (s.inner_points && s.leaf_marks)
        throw SettingError("face and inner points and a round of edge marks are two forms of the same tests: not both");
    if (s.inner_points && s.traversal == Traversal::breadth_first)
        throw SettingError(
            "face and inner points are made by the depth-first traversal only (derived edge marks "
            "work with either)");
    if (s.traversal == Traversal::breadth_first && (s.breadth_first.max_elements < kMinBreadthFirstElements ||
                                                    s.breadth_first.max_elements > kMaxBreadthFirstElements))
        throw SettingError("breadth-first elements " + std::to_string(s.breadth_first.max_elements) + " outside [" +
                           std::to_string(kMinBreadthFirstElements) + ", " + std::to_string(kMaxBreadthFirstElements) +
                           "]");
    // The blocks of the chunks in range, and of them those in the block
    // ranges; for block ranges given, only the chunks that hold some of
    // those are read.
    const std::vector<BlockRange> ranges =
        block_ranges(s, blocks, blocks.first_of_chunk(first_chunk), blocks.first_of_chunk(end_chunk), input);
    const bool every_block = s.block_ranges.empty() && s.blocks.first == 0 && s.blocks.end == BlockRange{}.end;
    if (!s.next_blocks) {
        plan.items = stream_items(ranges, blocks, s.blocks_per_item, every_block, first_chunk, end_chunk);
        for (const StreamItem& item : plan.items)
            plan.chunks += item.last_of_chunk;
    }
    if (s.piece_bytes < (1u << 16)) throw SettingError("piece size must be at least 64 KiB");
    plan.threads = pipeline_threads(s.threads);
    plan.tokens = std::max(1u, plan.threads * std::max(1u, s.tokens_per_thread));
    // Each chunk in flight holds a piece of up to piece_bytes, its hash
    // slots, and its encoded copy while it is written: about 2.5 times.
    const double buffers = 2.5 * double(plan.tokens) * double(s.piece_bytes);
    const double memory = physical_memory_bytes();
    if (buffers > 0.5 * memory) {
        char text[256];
        std::snprintf(text, sizeof text,
                      "%u chunks in flight with pieces of %.0f MiB need about %.1f GB of buffers, more than half this "
                      "machine's %.1f GB: use smaller pieces or fewer tokens",
                      plan.tokens, double(s.piece_bytes) / double(1 << 20), buffers * 1e-9, memory * 1e-9);
        throw SettingError(text);
    }
    return plan;
}

namespace {

[[noreturn, gnu::noinline]] void reject_leaf(const ChunkData& piece, const TetRecord& t, const std::string& input) {
    const Vec3& a = piece.vertices[t.v[0]].position;
    const Vec3& b = piece.vertices[t.v[1]].position;
    const Vec3& c = piece.vertices[t.v[2]].position;
    const Vec3& d = piece.vertices[t.v[3]].position;
    const double relative = relative_volume(a, b, c, d);
    char text[400];
    std::snprintf(text, sizeof text,
                  "%s: chunk %llu, tetrahedron %u: a leaf is %s (relative volume %.3g, the floor is %.0e; its corners "
                  "have levels "
                  "%u %u %u %u): the output is not written",
                  input.c_str(), static_cast<unsigned long long>(piece.source_chunk), t.origin,
                  relative < 0.0 ? "inverted" : "degenerate", relative, kDegenerateRelativeVolume,
                  piece.vertices[t.v[0]].level, piece.vertices[t.v[1]].level, piece.vertices[t.v[2]].level,
                  piece.vertices[t.v[3]].level);
    throw LeafRejected(text);
}

}  // namespace

void check_leaves(const ChunkData& piece, const std::string& input) {
    for (const TetRecord& t : piece.tets)
        if (!is_sound_tetrahedron(piece.vertices[t.v[0]].position, piece.vertices[t.v[1]].position,
                                  piece.vertices[t.v[2]].position, piece.vertices[t.v[3]].position)) [[unlikely]]
            reject_leaf(piece, t, input);
}

}  // namespace tetstream::detail
