// Fuzz target: the parsers of option values a user types, --split
// (criteria/field_criterion.h) and --chunks (stream/refine_job.h). The first
// byte picks the parser.
#include <stdexcept>
#include <string>

#include "fuzz_target.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/refine_job.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
    try {
        if (data[0] % 2 == 0) {
            tetstream::parse_split_rule(text);
        } else {
            const tetstream::ChunkRange r = tetstream::parse_chunk_range(text);
            if (!(r.end > r.first)) __builtin_trap();  // the contract: B above A
        }
    } catch (const tetstream::SettingError&) {  // --chunks
    } catch (const tetstream::GridError&) {  // --split
    }
    return 0;
}
