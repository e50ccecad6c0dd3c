// tetstream merge: a dataset's parts as one .tets file; see mesh_jobs.h.
#include "tetstream/stream/mesh_jobs.h"

namespace tetstream {

TetsSummary merge_dataset(const MergeOptions& o) {
    TetsReader in(o.input);  // checks the parts belong together and none is missing
    TetsHeader header = in.header();
    header.generator = o.generator;
    TetsWriter out(o.output, header);
    ProgressThrottle progress(o.progress, "merge", in.chunk_count());
    ChunkData chunk;
    std::size_t part = 0;
    for (std::uint64_t k = 0; k < in.chunk_count(); ++k) {
        while (k >= in.parts()[part].first_chunk + in.parts()[part].chunk_count)
            ++part;
        in.read_chunk(k, chunk);
        // A part of another format version is encoded again, in the output's.
        if (in.parts()[part].version_major == header.version_major)
            out.append_encoded_chunk(chunk, in.chunk_bytes());
        else
            out.append_chunk(chunk);
        progress.advance(1, out.bytes_written());
    }
    const TetsSummary s = out.finish(in.summary().source_chunk_count);
    progress.finish(out.bytes_written());
    return s;
}

}  // namespace tetstream
