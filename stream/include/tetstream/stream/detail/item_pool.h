// tetstream — the items of a pipeline (refine_stream_impl.h,
// chunk_pipeline.h): one per token, made before it runs, owned here, passed
// around by pointer, taken in the first stage and given back in the last.
//
// Contract: take() and give() from any thread, under the pool's lock; TBB
// never has more items in flight than tokens, so take() always finds one.
// join() on the thread that made the pool, after the pipeline (or after
// one of its stages threw): taking the lock once more orders the workers'
// last use of the pool before it is destroyed, and every item's last
// hand-off before the caller reads or frees it (tsan_handoff.h: TSan does
// not see TBB's own synchronisation).
#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "tetstream/stream/detail/tsan_handoff.h"

namespace tetstream::detail {

template <class T>
class ItemPool {
public:
    template <class Make>
    ItemPool(std::size_t count, Make&& make) {
        for (std::size_t i = 0; i < count; ++i) {
            items_.push_back(make());
            free_.push_back(items_.back().get());
            TETSTREAM_HANDOFF_RELEASE(free_.back());
        }
    }
    ItemPool(const ItemPool&) = delete;
    ItemPool& operator=(const ItemPool&) = delete;

    T* take() {
        T* item;
        {
            std::lock_guard lock(mutex_);
            item = free_.back();
            free_.pop_back();
        }
        TETSTREAM_HANDOFF_ACQUIRE(item);
        return item;
    }
    void give(T* item) {
        TETSTREAM_HANDOFF_RELEASE(item);
        std::lock_guard lock(mutex_);
        free_.push_back(item);
    }
    void join() {
        std::lock_guard lock(mutex_);
        for (const auto& item : items_)
            TETSTREAM_HANDOFF_ACQUIRE(item.get());
    }
    /// Every item, in flight or not (for the caller's clean-up after join).
    const std::vector<std::unique_ptr<T>>& items() const { return items_; }

private:
    std::mutex mutex_;
    std::vector<std::unique_ptr<T>> items_;
    std::vector<T*> free_;
};

}  // namespace tetstream::detail
