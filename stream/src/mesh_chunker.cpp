// tetstream — an input mesh written chunk by chunk; see mesh_chunker.h.
#include "tetstream/stream/mesh_chunker.h"

namespace tetstream {
namespace {

TetsHeader mesh_header(const std::string& generator) {
    TetsHeader header;
    header.kind = TetsKind::mesh;
    header.generator = generator;
    return header;
}

TetsHeader as_mesh(TetsHeader header) {
    header.kind = TetsKind::mesh;
    return header;
}

}  // namespace

// Skilling, "Programming the Hilbert curve" (2004): axes to transpose, then
// the transpose's bits interleaved.
std::uint64_t hilbert_index(std::array<std::uint32_t, 3> x) {
    constexpr int bits = 21;
    for (std::uint32_t q = 1u << (bits - 1); q > 1; q >>= 1) {
        const std::uint32_t p = q - 1;
        for (int i = 0; i < 3; ++i) {
            if (x[i] & q)
                x[0] ^= p;
            else {
                const std::uint32_t t = (x[0] ^ x[i]) & p;
                x[0] ^= t;
                x[i] ^= t;
            }
        }
    }
    for (int i = 1; i < 3; ++i)
        x[i] ^= x[i - 1];
    std::uint32_t t = 0;
    for (std::uint32_t q = 1u << (bits - 1); q > 1; q >>= 1)
        if (x[2] & q) t ^= q - 1;
    for (int i = 0; i < 3; ++i)
        x[i] ^= t;
    std::uint64_t h = 0;
    for (int b = bits - 1; b >= 0; --b)
        for (int i = 0; i < 3; ++i)
            h = (h << 1) | ((x[i] >> b) & 1u);
    return h;
}

MeshChunkWriter::MeshChunkWriter(const std::string& output, const std::string& generator, std::uint64_t chunk_count,
                                 const ProgressCallback& progress, std::string task)
    : writer_(output, mesh_header(generator)), callback_(progress), progress_(callback_, std::move(task), chunk_count) {}

MeshChunkWriter::MeshChunkWriter(const std::string& output, TetsHeader header, std::uint64_t chunk_count,
                                 const ProgressCallback& progress, std::string task)
    : writer_(output, as_mesh(std::move(header))),
      callback_(progress),
      progress_(callback_, std::move(task), chunk_count) {}

void MeshChunkWriter::begin_chunk() {
    chunk_.clear();
    chunk_.source_chunk = next_chunk_++;
    chunk_.sequence = 0;
    local_.clear();
}

void MeshChunkWriter::end_chunk() {
    writer_.append_chunk(chunk_);
    progress_.advance(1, writer_.bytes_written());
}

TetsSummary MeshChunkWriter::finish() {
    progress_.finish(writer_.bytes_written());
    return writer_.finish();
}

}  // namespace tetstream
