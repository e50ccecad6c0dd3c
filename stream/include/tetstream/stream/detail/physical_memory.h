// tetstream — the machine's physical memory, for the guards that refuse a
// job's buffers before they are allocated (refine's pieces, grid bands).
#pragma once

#include <unistd.h>

namespace tetstream {

inline double physical_memory_bytes() {
    return double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE));
}

}  // namespace tetstream
