// Fuzz target: the .tets reader (stream/src/tets_file.cpp), header, index,
// trailer and every chunk, as info --check, verify and refine read them.
#include "fuzz_target.h"
#include "tetstream/stream/tets_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    tetstream::fuzz::BytesFile file(data, size, ".tets");
    try {
        tetstream::TetsReader reader(file.path());
        tetstream::ChunkData chunk;
        for (std::uint64_t k = 0; k < reader.chunk_count(); ++k)
            reader.read_chunk(k, chunk);
    } catch (const tetstream::FormatError&) {
    } catch (const tetstream::IoError&) {
    }
    return 0;
}
