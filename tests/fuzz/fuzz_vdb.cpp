// Fuzz target: loading a .vdb file's grids (criteria/grid_set.h), the
// structure check before OpenVDB (vdb_file_check.h), then OpenVDB's reader
// and the value checks after it. Any error must be a GridError.
#include "fuzz_target.h"
#include "tetstream/criteria/grid_set.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    tetstream::fuzz::BytesFile file(data, size, ".vdb");
    try {
        tetstream::GridSet grids;
        grids.load(file.path());
    } catch (const tetstream::GridError&) {
    }
    return 0;
}
