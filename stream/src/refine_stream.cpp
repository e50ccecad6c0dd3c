// tetstream — the non-template parts of refine_stream; see refine_stream.h.
#include "tetstream/stream/refine_stream.h"

#include <tbb/info.h>

#include <algorithm>
#include <cstdio>

#include "tetstream/stream/detail/physical_memory.h"

namespace tetstream::detail {

StreamPlan plan_stream(const StreamSettings& s, const WorkBlocks& blocks, const std::string& input) {
    StreamPlan plan;
    const std::uint64_t input_chunks = blocks.chunk_count();
    plan.first_chunk = s.chunks.first;
    plan.end_chunk = std::min(s.chunks.end, input_chunks);
    if (plan.first_chunk > plan.end_chunk)
        throw SettingError(input + ": chunk range starts at " + std::to_string(plan.first_chunk) +
                           " but the file has " + std::to_string(input_chunks) + " chunks");
    if (s.blocks.first > s.blocks.end || (s.blocks.first > blocks.count() && s.blocks.first != s.blocks.end))
        throw SettingError(input + ": work block range " + std::to_string(s.blocks.first) + ":" +
                           std::to_string(s.blocks.end) + " is not within the file's " +
                           std::to_string(blocks.count()) + " blocks");
    // The blocks of the chunks in range, and of them those in the block
    // range; for a block range given, only the chunks that hold some of
    // those (none if it holds none of the chunks' blocks).
    const std::uint64_t lo = blocks.first_of_chunk(plan.first_chunk), hi = blocks.first_of_chunk(plan.end_chunk);
    plan.first_block = std::clamp(s.blocks.first, lo, hi);
    plan.end_block = std::clamp(s.blocks.end, plan.first_block, hi);
    const bool every_block = s.blocks.first == 0 && s.blocks.end == BlockRange{}.end;
    if (!every_block && plan.first_block == plan.end_block) {
        plan.end_chunk = plan.first_chunk;
    } else if (!every_block) {
        plan.first_chunk = blocks.chunk_of(plan.first_block);
        plan.end_chunk = blocks.chunk_of(plan.end_block - 1) + 1;
    }
    if (s.piece_bytes < (1u << 16)) throw SettingError("piece size must be at least 64 KiB");
    // TBB runs no more workers than the machine has: more would be reported
    // and sized for (a piece buffer per token) without running.
    const unsigned available = static_cast<unsigned>(tbb::info::default_concurrency());
    plan.threads = s.threads ? std::min(s.threads, available) : available;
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
                  "%s: chunk %llu, tetrahedron %u: a leaf is %s (relative volume %.3g, the floor is %.0e; its corners have levels "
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
