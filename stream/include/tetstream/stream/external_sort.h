// tetstream — an external merge sort of fixed-size records, for data larger
// than memory (Knuth, The Art of Computer Programming, vol. 3, section 5.4,
// "External sorting": sorted runs, then k-way merges).
//
// Records are gathered in memory up to a budget, sorted and written as a run
// to one scratch file; when the input ends, the runs are merged, as many at
// a time as the budget has room for block buffers, in as many passes as that
// takes, the last pass read straight by the caller. Memory is the budget,
// never the data: a bounded-memory import sorts its tetrahedra this way.
//
// Thread safety: one thread at a time. The scratch files are ScratchFiles
// (atomic_file.h), unlinked as soon as they are made: nothing is left behind
// however the process ends.
#pragma once

#include <algorithm>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {

/// Sorts records of a trivially copyable type T by `Less`, a strict weak
/// order, in memory bounded by `memory_bytes`. Records Less finds
/// equivalent come out in an unspecified order: make it a total order (a
/// record's input index as the last key) for an output that does not
/// depend on the budget.
///
/// Use: push() every record, finish(), then next() until it returns false.
/// Throws IoError (naming `label`) where a scratch file cannot be written
/// or read, SettingError where the budget cannot hold 64 records.
template <class T, class Less = std::less<T>>
class ExternalSorter {
    static_assert(std::is_trivially_copyable_v<T>, "records are written and read as bytes");

public:
    /// The scratch files go to `directory`.
    ExternalSorter(const std::string& directory, std::string label, std::size_t memory_bytes, Less less = {});

    void push(const T& record);
    /// Ends the input: the last run is sorted, and the runs merged down to
    /// as many as one final merge can read at once.
    void finish();
    /// The next record in order; false when every record has been given.
    bool next(T& record);

    std::uint64_t size() const { return size_; }
    /// The sorted runs the input was written as (0: it fitted in memory).
    std::uint64_t runs() const { return first_runs_; }
    /// The merge passes before the final merge (0: one merge sufficed).
    unsigned merge_passes() const { return passes_; }

private:
    struct Run {
        std::uint64_t offset, count;  // in records, within the run file
    };
    // A run being read a block at a time.
    struct RunReader {
        Run run;
        std::vector<T> block;
        std::size_t at = 0;
    };

    void write_run(std::FILE* file, const T* records, std::size_t n);
    void flush_buffer();
    // Merges runs [first, last) of runs_ into one run of `out`; the merged
    // run is appended to `merged`.
    void merge_group(std::size_t first, std::size_t last, std::FILE* out, std::vector<Run>& merged);
    void open_readers(std::size_t first, std::size_t last);
    bool refill(RunReader& r);
    bool pop(T& record);
    bool reads_later(std::size_t a, std::size_t b) const;
    void fail(const std::string& what) const;

    std::string directory_, label_;
    Less less_;
    std::size_t buffer_records_, block_records_, fan_in_;
    std::vector<T> buffer_;
    std::unique_ptr<ScratchFile> runs_file_, spare_file_;
    std::vector<Run> runs_;
    std::uint64_t written_ = 0;  // records in the current run file
    std::vector<RunReader> readers_;
    std::vector<std::size_t> heap_;  // reader indices, least record on top
    std::size_t given_ = 0;          // records given by next() from memory
    std::uint64_t size_ = 0, first_runs_ = 0;
    unsigned passes_ = 0;
    bool finished_ = false, in_memory_ = false;
};

// ---------------------------------------------------------------------------
// Implementation.

template <class T, class Less>
ExternalSorter<T, Less>::ExternalSorter(const std::string& directory, std::string label, std::size_t memory_bytes,
                                        Less less)
    : directory_(directory), label_(std::move(label)), less_(less) {
    if (memory_bytes / sizeof(T) < 64)
        throw SettingError(label_ + ": a sort's memory must hold 64 records (" + std::to_string(64 * sizeof(T)) +
                           " bytes), not " + std::to_string(memory_bytes));
    buffer_records_ = memory_bytes / sizeof(T);
    // Sixteen blocks in the budget, up to 1 MiB each: a merge reads
    // `fan_in_` runs at once and writes through one more block.
    block_records_ = std::clamp<std::size_t>(buffer_records_ / 16, 1, std::max<std::size_t>(1, (1u << 20) / sizeof(T)));
    fan_in_ = std::max<std::size_t>(2, buffer_records_ / block_records_ - 1);
}

template <class T, class Less>
void ExternalSorter<T, Less>::fail(const std::string& what) const {
    throw IoError(label_ + ": " + what + ": " + std::strerror(errno));
}

template <class T, class Less>
void ExternalSorter<T, Less>::push(const T& record) {
    if (finished_) throw std::logic_error("ExternalSorter::push after finish");
    // The whole budget at the first record, never grown past it (growing
    // would hold the old buffer beside the new).
    if (buffer_.capacity() == 0) buffer_.reserve(buffer_records_);
    if (buffer_.size() == buffer_records_) flush_buffer();
    buffer_.push_back(record);
    ++size_;
}

template <class T, class Less>
void ExternalSorter<T, Less>::write_run(std::FILE* file, const T* records, std::size_t n) {
    if (n && std::fwrite(records, sizeof(T), n, file) != n) fail("cannot write a sorted run (disk full?)");
}

template <class T, class Less>
void ExternalSorter<T, Less>::flush_buffer() {
    if (!runs_file_) runs_file_ = std::make_unique<ScratchFile>(directory_, label_);
    std::sort(buffer_.begin(), buffer_.end(), less_);
    write_run(runs_file_->stream(), buffer_.data(), buffer_.size());
    runs_.push_back({written_, buffer_.size()});
    written_ += buffer_.size();
    buffer_.clear();
}

template <class T, class Less>
void ExternalSorter<T, Less>::finish() {
    if (finished_) return;
    finished_ = true;
    if (runs_.empty()) {
        // Everything fitted: sorted where it is, given from memory.
        std::sort(buffer_.begin(), buffer_.end(), less_);
        in_memory_ = true;
        return;
    }
    if (!buffer_.empty()) flush_buffer();
    std::vector<T>().swap(buffer_);  // the budget passes to the merge's blocks
    first_runs_ = runs_.size();
    while (runs_.size() > fan_in_) {
        if (!spare_file_) spare_file_ = std::make_unique<ScratchFile>(directory_, label_);
        std::FILE* out = spare_file_->stream();
        if (std::fflush(out) != 0 || std::fseek(out, 0, SEEK_SET) != 0) fail("cannot rewind a run file");
        std::vector<Run> merged;
        written_ = 0;
        for (std::size_t first = 0; first < runs_.size(); first += fan_in_)
            merge_group(first, std::min(runs_.size(), first + fan_in_), out, merged);
        runs_ = std::move(merged);
        std::swap(runs_file_, spare_file_);
        ++passes_;
    }
    open_readers(0, runs_.size());
}

template <class T, class Less>
void ExternalSorter<T, Less>::merge_group(std::size_t first, std::size_t last, std::FILE* out,
                                          std::vector<Run>& merged) {
    open_readers(first, last);
    std::vector<T> block;
    block.reserve(block_records_);
    const std::uint64_t start = written_;
    T record;
    while (pop(record)) {
        block.push_back(record);
        if (block.size() == block_records_) {
            write_run(out, block.data(), block.size());
            written_ += block.size();
            block.clear();
        }
    }
    write_run(out, block.data(), block.size());
    written_ += block.size();
    merged.push_back({start, written_ - start});
}

template <class T, class Less>
void ExternalSorter<T, Less>::open_readers(std::size_t first, std::size_t last) {
    if (std::fflush(runs_file_->stream()) != 0) fail("cannot write a sorted run (disk full?)");
    readers_.clear();
    heap_.clear();
    readers_.reserve(last - first);
    for (std::size_t r = first; r < last; ++r)
        readers_.push_back({runs_[r], {}, 0});
    for (std::size_t i = 0; i < readers_.size(); ++i)
        if (refill(readers_[i])) heap_.push_back(i);
    auto later = [this](std::size_t a, std::size_t b) { return reads_later(a, b); };
    std::make_heap(heap_.begin(), heap_.end(), later);
}

// The heap's order: readers by their current record, ties by reader, so
// that a run's records never overtake an earlier run's equivalent ones.
template <class T, class Less>
bool ExternalSorter<T, Less>::reads_later(std::size_t a, std::size_t b) const {
    const T& x = readers_[a].block[readers_[a].at];
    const T& y = readers_[b].block[readers_[b].at];
    return less_(y, x) || (!less_(x, y) && a > b);
}

template <class T, class Less>
bool ExternalSorter<T, Less>::refill(RunReader& r) {
    if (r.at < r.block.size()) return true;
    if (r.run.count == 0) return false;
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(r.run.count, block_records_));
    r.block.resize(n);
    runs_file_->read_at(r.block.data(), n * sizeof(T), r.run.offset * sizeof(T));
    r.run.offset += n;
    r.run.count -= n;
    r.at = 0;
    return true;
}

template <class T, class Less>
bool ExternalSorter<T, Less>::pop(T& record) {
    if (heap_.empty()) return false;
    auto later = [this](std::size_t a, std::size_t b) { return reads_later(a, b); };
    std::pop_heap(heap_.begin(), heap_.end(), later);
    RunReader& r = readers_[heap_.back()];
    record = r.block[r.at++];
    if (refill(r))
        std::push_heap(heap_.begin(), heap_.end(), later);
    else
        heap_.pop_back();
    return true;
}

template <class T, class Less>
bool ExternalSorter<T, Less>::next(T& record) {
    if (!finished_) throw std::logic_error("ExternalSorter::next before finish");
    if (in_memory_) {
        if (given_ == buffer_.size()) return false;
        record = buffer_[given_++];
        return true;
    }
    return pop(record);
}

}  // namespace tetstream
