// tetstream — the chunks of a .tets file (or dataset) through a pipeline of
// three stages, in the shape of oneTBB's parallel_pipeline text filter:
//   1. serial in order: read chunk k's encoded bytes (TetsReader);
//   2. parallel: check and decode them, then work(k, chunk, slot);
//   3. serial in order: collect(k, chunk, slot).
// The out-of-core passes over a file that are not a refinement (verify,
// export) are a per-chunk part that needs nothing but the chunk, which runs
// on every core, and a part that must see the chunks in file order (faces
// matched across chunks, points numbered, output written), which runs in
// stage 3 on one thread at a time.
//
// Contract: for_each_chunk(reader, first, end, settings, work, collect)
// calls work then collect once for each chunk k of [first, end), collect in
// increasing k. Slot is the caller's state of one chunk in flight (its
// results), default-constructed once per token and reused from chunk to
// chunk so that its buffers keep their capacity: work must reset what it
// fills. At most threads x items_per_thread chunks are in flight, each with
// its encoded bytes, its decoded chunk and its slot: that bounds memory.
// The first exception any stage throws stops the pipeline and propagates.
// Thread safety: work runs on several chunks at once, each with its own
// slot; collect runs one call at a time; the reader is used by stage 1 and
// decode_chunk only. Stage order is the only synchronisation the caller
// needs: a slot written by work is read by collect after it.
#pragma once

#include <tbb/info.h>
#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "tetstream/stream/detail/item_pool.h"
#include "tetstream/stream/detail/run_pipeline.h"
#include "tetstream/stream/detail/tsan_handoff.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {

struct ChunkPipelineSettings {
    unsigned threads = 0;             ///< 0: every core TBB sees; more are clipped to those
    unsigned items_per_thread = 2;    ///< chunks in flight a thread
};

/// The threads a pipeline (this one, refine's, the plan's probe) runs for
/// `requested` threads: 0 is every core TBB sees, and more than those are
/// clipped to them (TBB would not run them, only size buffers for them).
inline unsigned pipeline_threads(unsigned requested) {
    const auto available = static_cast<unsigned>(std::max(1, tbb::info::default_concurrency()));
    return requested ? std::min(requested, available) : available;
}

template <class Slot, class Work, class Collect>
void for_each_chunk(TetsReader& reader, std::uint64_t first, std::uint64_t end, const ChunkPipelineSettings& s,
                    Work&& work, Collect&& collect) {
    struct Item {
        std::uint64_t chunk = 0;
        std::vector<unsigned char> bytes;
        ChunkData data;
        Slot slot;
    };
    const unsigned threads = pipeline_threads(s.threads);
    const std::size_t tokens = std::size_t(threads) * std::max(1u, s.items_per_thread);
    detail::ItemPool<Item> pool(tokens, [] { return std::make_unique<Item>(); });
    std::uint64_t next = first;
    // Hand-off tokens for ThreadSanitizer (tsan_handoff.h): &next for the
    // first stage's state, &collect for the last's, each Item for itself.
    // A stage hands its item (and its own state) on when it returns, and
    // back to the thread that cleans up when it throws.
    struct HandBack {
        const void* item;
        const void* state;
        ~HandBack() {
            TETSTREAM_HANDOFF_RELEASE(item);
            if (state) TETSTREAM_HANDOFF_RELEASE(state);
        }
    };
    TETSTREAM_HANDOFF_RELEASE(&next);
    TETSTREAM_HANDOFF_RELEASE(&collect);
    auto read_stage = [&](tbb::flow_control& fc) -> Item* {
        TETSTREAM_HANDOFF_ACQUIRE(&detail::kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(&next);
        if (next >= end) {
            fc.stop();
            TETSTREAM_HANDOFF_RELEASE(&next);
            return nullptr;
        }
        Item* const item = pool.take();
        const HandBack hand_back{item, &next};
        item->chunk = next++;
        reader.read_chunk_bytes(item->chunk, item->bytes);
        return item;
    };
    auto work_stage = [&](Item* item) -> Item* {
        TETSTREAM_HANDOFF_ACQUIRE(&detail::kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(item);
        const HandBack hand_back{item, nullptr};
        reader.decode_chunk(item->chunk, item->bytes, item->data);
        work(item->chunk, static_cast<const ChunkData&>(item->data), item->slot);
        return item;
    };
    auto collect_stage = [&](Item* item) {
        TETSTREAM_HANDOFF_ACQUIRE(&detail::kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(item);
        TETSTREAM_HANDOFF_ACQUIRE(&collect);
        {
            const HandBack hand_back{item, &collect};
            collect(item->chunk, static_cast<const ChunkData&>(item->data), item->slot);
        }
        pool.give(item);
    };
    // Back on the calling thread, before the items are freed.
    auto join = [&] {
        pool.join();
        TETSTREAM_HANDOFF_ACQUIRE(&collect);
        TETSTREAM_HANDOFF_ACQUIRE(&next);
    };
    try {
        detail::run_serial_parallel_serial<Item>(threads, tokens, read_stage, work_stage, collect_stage);
    } catch (...) {
        join();
        throw;
    }
    join();
}

}  // namespace tetstream
