// tetstream — the one shape of our pipelines (refine_stream_impl.h,
// chunk_pipeline.h), oneTBB's text-filter example: a serial-in-order first
// stage, a parallel middle one, a serial-in-order last one, `tokens` items
// in flight, on an arena of `threads` threads.
//
// Contract: every stage body starts with
// TETSTREAM_HANDOFF_ACQUIRE(&kStagesBuilt): TBB builds its copies of the
// stage objects on the calling thread and its workers read them, a hand-off
// ThreadSanitizer cannot see (tsan_handoff.h). Exceptions from a stage
// propagate from run_serial_parallel_serial; the caller cleans up.
#pragma once

#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <cstddef>

#include "tetstream/stream/detail/tsan_handoff.h"

namespace tetstream::detail {

/// Hand-off token for the stage objects; its address is all that is used.
inline constexpr char kStagesBuilt = 0;

template <class Item, class First, class Middle, class Last>
void run_serial_parallel_serial(unsigned threads, std::size_t tokens, const First& first, const Middle& middle,
                                const Last& last) {
    tbb::task_arena arena(static_cast<int>(threads));
    arena.execute([&] {
        const tbb::filter<void, void> stages =
            tbb::make_filter<void, Item*>(tbb::filter_mode::serial_in_order, first) &
            tbb::make_filter<Item*, Item*>(tbb::filter_mode::parallel, middle) &
            tbb::make_filter<Item*, void>(tbb::filter_mode::serial_in_order, last);
        TETSTREAM_HANDOFF_RELEASE(&kStagesBuilt);
        tbb::parallel_pipeline(tokens, stages);
    });
}

}  // namespace tetstream::detail
