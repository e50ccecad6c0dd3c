// tetstream-mpi — the dynamic handout of a dataset's units over MPI.
//
// Rank 0 keeps the queue of the units still to refine (UnitQueue). Its main
// thread serves the other ranks (serve_units): each asks for one unit at a
// time (request_unit), from its pipeline's serial input stage, when it has
// issued the previous unit's blocks, so a rank that finishes early simply
// takes more and no rank's pipeline drains between units. Rank 0 refines
// too, on another thread, taking units from the same queue directly.
//
// MPI use: request_unit may be called from any one thread at a time
// (MPI_THREAD_SERIALIZED); on rank 0 only the main thread calls MPI. A
// message each way per unit: units are thousandths of a job, so the
// messages cost nothing measurable (docs/cluster.md).
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <vector>

namespace tetstream::mpi {

/// The units to hand out, in order; thread safe.
class UnitQueue {
public:
    explicit UnitQueue(std::vector<std::uint64_t> units) : units_(std::move(units)) {}
    /// The next unit; false when none is left.
    bool take(std::uint64_t& unit) {
        std::lock_guard lock(mutex_);
        if (next_ == units_.size()) return false;
        unit = units_[next_++];
        return true;
    }

private:
    std::mutex mutex_;
    std::vector<std::uint64_t> units_;
    std::size_t next_ = 0;
};

/// Rank 0's main thread: answers requests until every other rank of
/// `ranks` has been told that no unit is left. Returns how many units each
/// rank was handed (rank 0's own are not counted here).
std::vector<std::uint64_t> serve_units(UnitQueue& queue, int ranks);

/// Any other rank: asks rank 0 for a unit; false when none is left.
bool request_unit(std::uint64_t& unit);

}  // namespace tetstream::mpi
