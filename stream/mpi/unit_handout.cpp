// tetstream-mpi — the dynamic handout of units; see unit_handout.h.
#include "unit_handout.h"

#include <mpi.h>

#include <chrono>
#include <thread>

namespace tetstream::mpi {
namespace {

constexpr int kAskTag = 11, kUnitTag = 12;
constexpr std::uint64_t kNoUnit = ~std::uint64_t(0);

}  // namespace

std::vector<std::uint64_t> serve_units(UnitQueue& queue, int ranks) {
    std::vector<std::uint64_t> handed(static_cast<std::size_t>(ranks), 0);
    int waiting = ranks - 1;  // ranks not yet told that nothing is left
    std::uint64_t ask = 0;
    MPI_Request request = MPI_REQUEST_NULL;
    if (waiting > 0) MPI_Irecv(&ask, 1, MPI_UINT64_T, MPI_ANY_SOURCE, kAskTag, MPI_COMM_WORLD, &request);
    while (waiting > 0) {
        int arrived = 0;
        MPI_Status status;
        MPI_Test(&request, &arrived, &status);
        if (!arrived) {
            // Polled, not waited on: a blocking receive would spin a core
            // that rank 0's own refinement needs.
            std::this_thread::sleep_for(std::chrono::microseconds(200));
            continue;
        }
        std::uint64_t unit = kNoUnit;
        const bool given = queue.take(unit);
        MPI_Send(&unit, 1, MPI_UINT64_T, status.MPI_SOURCE, kUnitTag, MPI_COMM_WORLD);
        if (given)
            ++handed[static_cast<std::size_t>(status.MPI_SOURCE)];
        else
            --waiting;
        if (waiting > 0) MPI_Irecv(&ask, 1, MPI_UINT64_T, MPI_ANY_SOURCE, kAskTag, MPI_COMM_WORLD, &request);
    }
    return handed;
}

bool request_unit(std::uint64_t& unit) {
    const std::uint64_t ask = 0;
    MPI_Send(&ask, 1, MPI_UINT64_T, 0, kAskTag, MPI_COMM_WORLD);
    MPI_Recv(&unit, 1, MPI_UINT64_T, 0, kUnitTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    return unit != kNoUnit;
}

}  // namespace tetstream::mpi
