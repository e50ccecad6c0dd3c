// tetstream export: a .tets file as an indexed mesh (.vtu, .pvtu, .msh,
// .mesh); see mesh_jobs.h.
//
// One pass over the chunks numbers the points (CrossChunkNumbering,
// vertex_numbering.h): each chunk's seam is found on every core, the
// numbering runs in file order (chunk_pipeline.h). Points,
// their data and the connectivity are spooled to temporary files next to the
// output, because each format wants each array (or section) contiguous and
// prefixed by its size; the output is then assembled from the spools into an
// AtomicOutputFile (atomic_file.h), under its name only when complete.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <unordered_map>

#include "tetstream/core/geometry.h"
#include "tetstream/stream/progress.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/core/printable.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/vertex_numbering.h"
#include "file_extension.h"
#include "spool.h"
#include "xml_text.h"

namespace tetstream {
namespace {

namespace fs = std::filesystem;
using detail::Spool;
using detail::xml_attribute;

/// The output file (AtomicOutputFile: under its name only when committed).
class Output {
public:
    explicit Output(std::string path) : file_(std::make_unique<AtomicOutputFile>(std::move(path))) {}
    void operator()(const void* data, std::size_t n) { file_->write(data, n); }
    void text(const std::string& s) { (*this)(s.data(), s.size()); }
    template <class T>
    void put(const T& v) {
        (*this)(&v, sizeof v);
    }
    void commit() { file_->commit(); }
    /// Written but not yet under its name: closed (its descriptor freed),
    /// committed later by the caller with the other files of a set.
    std::unique_ptr<AtomicOutputFile> release_uncommitted() {
        file_->close_for_path_writer();
        return std::move(file_);
    }

private:
    std::unique_ptr<AtomicOutputFile> file_;
};

/// Points, point data and connectivity of a chunk range, numbered.
struct Spools {
    /// Scratch files in `directory`, named after `output` in messages.
    Spools(const std::string& directory, const std::string& output, std::uint32_t attributes)
        : points(directory, output + " (points spool)"),
          levels(directory, output + " (levels spool)"),
          connectivity(directory, output + " (cells spool)") {
        for (std::uint32_t a = 0; a < attributes; ++a)
            attribute.push_back(
                std::make_unique<Spool>(directory, output + " (attribute " + std::to_string(a) + " spool)"));
    }
    Spool points, levels, connectivity;
    std::vector<std::unique_ptr<Spool>> attribute;
    std::uint64_t point_count = 0, tet_count = 0;
};

/// A chunk in flight (a chunk_pipeline.h slot): its seam vertices.
struct SeamOfChunk {
    FaceMatchScratch scratch;
    std::vector<std::uint8_t> on_seam;
};

/// One piece's points, point data and connectivity of a chunk, gathered in
/// memory and written to the spools in one call each (a write a value
/// would cost more than the numbering).
class ChunkSpooler {
public:
    void spool(const ChunkData& c, const std::vector<std::uint8_t>& on_seam, std::uint64_t k,
               CrossChunkNumbering& numbering, Spools& s) {
        const std::size_t attributes = s.attribute.size();
        points_.clear();
        levels_.clear();
        attributes_.resize(attributes);
        for (std::vector<double>& values : attributes_)
            values.clear();
        numbering.number_with_seam(c, k, on_seam, global_, [&](std::size_t i) {
            const Vertex& v = c.vertices[i];
            points_.insert(points_.end(), v.position.begin(), v.position.end());
            levels_.push_back(static_cast<std::int32_t>(v.level));
            for (std::size_t a = 0; a < attributes; ++a)
                attributes_[a].push_back(v.attributes[a]);
        });
        connectivity_.clear();
        for (const TetRecord& t : c.tets)
            for (int j = 0; j < 4; ++j)
                connectivity_.push_back(global_[t.v[j]]);
        s.points.write(points_.data(), points_.size() * sizeof(double));
        s.levels.write(levels_.data(), levels_.size() * sizeof(std::int32_t));
        for (std::size_t a = 0; a < attributes; ++a)
            s.attribute[a]->write(attributes_[a].data(), attributes_[a].size() * sizeof(double));
        s.connectivity.write(connectivity_.data(), connectivity_.size() * sizeof(std::uint64_t));
        s.tet_count += c.tets.size();
    }

private:
    std::vector<std::uint64_t> global_, connectivity_;
    std::vector<double> points_;
    std::vector<std::int32_t> levels_;
    std::vector<std::vector<double>> attributes_;
};

/// Numbers and spools the chunks of each range (consecutive, together the
/// chunks [ranges.front().first, ranges.back().second)), every range its
/// own numbering: open(p) gives range p's spools, close(p, spools) takes
/// them after its last chunk. The seams are found on every core; the
/// numbering and the spooling run in chunk order, beside them.
void spool_ranges(TetsReader& in, const std::vector<std::pair<std::uint64_t, std::uint64_t>>& ranges,
                  const std::function<std::unique_ptr<Spools>(std::size_t)>& open,
                  const std::function<void(std::size_t, Spools&)>& close, ExportReport& report,
                  ProgressThrottle& progress, unsigned threads) {
    std::size_t p = 0;
    std::unique_ptr<Spools> spools = open(0);
    std::unique_ptr<CrossChunkNumbering> numbering = std::make_unique<CrossChunkNumbering>(in.path());
    auto close_range = [&] {
        spools->point_count = numbering->point_count();
        report.shared_points += numbering->shared_points();
        close(p, *spools);
        spools.reset();
        if (++p == ranges.size()) return;
        spools = open(p);
        numbering = std::make_unique<CrossChunkNumbering>(in.path());
    };
    ChunkSpooler spooler;
    for_each_chunk<SeamOfChunk>(
        in, ranges.front().first, ranges.back().second, ChunkPipelineSettings{threads},
        [&](std::uint64_t k, const ChunkData& c, SeamOfChunk& seam) {
            CrossChunkNumbering::find_seam(c, k, in.path(), seam.scratch, seam.on_seam);
        },
        [&](std::uint64_t k, const ChunkData& c, const SeamOfChunk& seam) {
            while (k >= ranges[p].second)
                close_range();
            spooler.spool(c, seam.on_seam, k, *numbering, *spools);
            report.peak_boundary_map = std::max<std::uint64_t>(report.peak_boundary_map, numbering->seam_vertices());
            progress.advance(1, 0);
        });
    while (p < ranges.size())
        close_range();
}

// --- VTK XML unstructured grid, appended raw, UInt64 headers -----------------

/// Writes a .vtu file; commits it unless `uncommitted` is given, which then
/// receives it written but not yet under its name (a .pvtu's piece).
/// The point-data array name of attribute `a`, escaped for XML. "level" is
/// export's own array; two arrays of one name would hide one of them.
std::string attribute_array_name(const std::string& file, const TetsHeader& header, std::uint32_t a) {
    const std::string& name = header.attribute_names[a];
    if (name == "level")
        throw FormatError(file + ": attribute " + std::to_string(a) +
                          " is named 'level', the name of the leaves' level array export writes");
    for (std::uint32_t b = 0; b < a; ++b)
        if (!name.empty() && header.attribute_names[b] == name)
            throw FormatError(file + ": attributes " + std::to_string(b) + " and " + std::to_string(a) +
                              " are both named '" + printable(name) + "'");
    return name.empty() ? "attribute" + std::to_string(a) : xml_attribute(name);
}

void write_vtu(const std::string& path, const TetsHeader& header, Spools& s,
               std::unique_ptr<AtomicOutputFile>* uncommitted = nullptr) {
    struct Array {
        std::string name, type;
        int components;
        std::uint64_t bytes;
        bool point_data;
    };
    std::vector<Array> arrays;
    arrays.push_back({"Points", "Float64", 3, s.points.bytes(), false});
    arrays.push_back({"connectivity", "Int64", 1, s.connectivity.bytes(), false});
    arrays.push_back({"offsets", "Int64", 1, s.tet_count * 8, false});
    arrays.push_back({"types", "UInt8", 1, s.tet_count, false});
    arrays.push_back({"level", "Int32", 1, s.levels.bytes(), true});
    for (std::uint32_t a = 0; a < header.attribute_count; ++a)
        arrays.push_back({attribute_array_name(path, header, a), "Float64", 1, s.attribute[a]->bytes(), true});
    std::vector<std::uint64_t> offset(arrays.size());
    std::uint64_t at = 0;
    for (std::size_t i = 0; i < arrays.size(); ++i) {
        offset[i] = at;
        at += 8 + arrays[i].bytes;
    }
    auto data_array = [&](std::size_t i) {
        const Array& a = arrays[i];
        return "<DataArray type=\"" + a.type + "\" Name=\"" + a.name + "\" NumberOfComponents=\"" +
               std::to_string(a.components) + "\" format=\"appended\" offset=\"" + std::to_string(offset[i]) + "\"/>\n";
    };
    std::string xml =
        "<?xml version=\"1.0\"?>\n"
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
        "<UnstructuredGrid>\n<Piece NumberOfPoints=\"" +
        std::to_string(s.point_count) + "\" NumberOfCells=\"" + std::to_string(s.tet_count) + "\">\n<PointData>\n";
    for (std::size_t i = 4; i < arrays.size(); ++i)
        xml += data_array(i);
    xml += "</PointData>\n<Points>\n" + data_array(0) + "</Points>\n<Cells>\n" + data_array(1) + data_array(2) +
           data_array(3) + "</Cells>\n</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_";
    Output out(path);
    out.text(xml);
    for (std::size_t i = 0; i < arrays.size(); ++i) {
        out.put<std::uint64_t>(arrays[i].bytes);
        if (i == 0) s.points.copy_to(out);
        if (i == 1) s.connectivity.copy_to(out);
        if (i == 2) {
            std::vector<std::int64_t> buf;
            for (std::uint64_t c = 0; c < s.tet_count;) {
                buf.clear();
                for (; c < s.tet_count && buf.size() < (1u << 16); ++c)
                    buf.push_back(static_cast<std::int64_t>(4 * (c + 1)));
                out(buf.data(), buf.size() * 8);
            }
        }
        if (i == 3) {
            std::vector<std::uint8_t> buf(1 << 16, 10);  // VTK_TETRA
            for (std::uint64_t left = s.tet_count; left;) {
                const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, buf.size()));
                out(buf.data(), n);
                left -= n;
            }
        }
        if (i == 4) s.levels.copy_to(out);
        if (i >= 5) s.attribute[i - 5]->copy_to(out);
    }
    out.text("\n</AppendedData>\n</VTKFile>\n");
    if (uncommitted)
        *uncommitted = out.release_uncommitted();
    else
        out.commit();
}

// --- Gmsh MSH 4.1 binary ------------------------------------------------------

void write_msh(const std::string& path, Spools& s) {
    Output out(path);
    out.text("$MeshFormat\n4.1 1 8\n");
    out.put<std::int32_t>(1);
    out.text("\n$EndMeshFormat\n$Nodes\n");
    const std::uint64_t n = s.point_count, m = s.tet_count;
    for (std::uint64_t v : {std::uint64_t(1), n, std::uint64_t(n ? 1 : 0), n})
        out.put(v);
    out.put<std::int32_t>(3);  // entity dimension
    out.put<std::int32_t>(1);  // entity tag
    out.put<std::int32_t>(0);  // not parametric
    out.put<std::uint64_t>(n);
    std::vector<std::uint64_t> buf;
    for (std::uint64_t t = 0; t < n;) {
        buf.clear();
        for (; t < n && buf.size() < (1u << 16); ++t)
            buf.push_back(t + 1);
        out(buf.data(), buf.size() * 8);
    }
    s.points.copy_to(out);
    out.text("\n$EndNodes\n$Elements\n");
    for (std::uint64_t v : {std::uint64_t(1), m, std::uint64_t(m ? 1 : 0), m})
        out.put(v);
    out.put<std::int32_t>(3);
    out.put<std::int32_t>(1);
    out.put<std::int32_t>(4);  // 4-node tetrahedron
    out.put<std::uint64_t>(m);
    std::uint64_t tag = 0;
    std::uint64_t in_row = 0;
    std::vector<std::uint64_t> row;
    s.connectivity.copy_to([&](const unsigned char* data, std::size_t bytes) {
        for (std::size_t i = 0; i < bytes; i += 8) {
            std::uint64_t id;
            std::memcpy(&id, data + i, 8);
            if (in_row == 0) row.push_back(++tag);
            row.push_back(id + 1);
            in_row = (in_row + 1) % 4;
        }
        out(row.data(), row.size() * 8);
        row.clear();
    });
    out.text("\n$EndElements\n");
    out.commit();
}

// --- MEDIT .mesh ASCII --------------------------------------------------------

void write_medit(const std::string& path, Spools& s) {
    Output out(path);
    out.text("MeshVersionFormatted 2\nDimension 3\nVertices\n" + std::to_string(s.point_count) + "\n");
    // Levels go in the reference column: read points and levels in step.
    s.points.rewind();
    s.levels.rewind();
    std::vector<double> xyz(3 << 16);
    std::vector<std::int32_t> level(1 << 16);
    char line[160];
    std::string text;
    for (std::uint64_t done = 0; done < s.point_count;) {
        const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(s.point_count - done, level.size()));
        s.points.read(xyz.data(), n * 24);
        s.levels.read(level.data(), n * 4);
        text.clear();
        for (std::size_t i = 0; i < n; ++i) {
            const int len = std::snprintf(line, sizeof line, "%.17g %.17g %.17g %d\n", xyz[3 * i], xyz[3 * i + 1],
                                          xyz[3 * i + 2], level[i]);
            text.append(line, static_cast<std::size_t>(len));
        }
        out.text(text);
        done += n;
    }
    out.text("Tetrahedra\n" + std::to_string(s.tet_count) + "\n");
    int in_row = 0;
    s.connectivity.copy_to([&](const unsigned char* data, std::size_t bytes) {
        text.clear();
        for (std::size_t i = 0; i < bytes; i += 8) {
            std::uint64_t id;
            std::memcpy(&id, data + i, 8);
            text += std::to_string(id + 1);
            text += ++in_row == 4 ? " 1\n" : " ";
            if (in_row == 4) in_row = 0;
        }
        out.text(text);
    });
    out.text("End\n");
    out.commit();
}

/// The chunk ranges of a .pvtu's pieces: a dataset's parts (so ParaView
/// reads each part in parallel), consecutive parts grouped past
/// kMaxPieces; a file's chunks `per_piece` at a time.
std::vector<std::pair<std::uint64_t, std::uint64_t>> piece_ranges(const TetsReader& in, std::uint64_t per_piece) {
    constexpr std::uint64_t kMaxPieces = 2048;  // uncommitted outputs at once: atomic_file.cpp's slots
    std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
    if (in.is_dataset()) {
        const auto& parts = in.parts();
        const std::uint64_t group = std::max<std::uint64_t>(1, (parts.size() + kMaxPieces - 1) / kMaxPieces);
        for (std::size_t p = 0; p < parts.size(); p += group) {
            const TetsPart& last = parts[std::min(parts.size(), p + group) - 1];
            ranges.emplace_back(parts[p].first_chunk, last.first_chunk + last.chunk_count);
        }
    } else {
        if (per_piece == 0) throw SettingError("chunks per piece must be positive");
        per_piece = std::max(per_piece, (in.chunk_count() + kMaxPieces - 1) / kMaxPieces);
        for (std::uint64_t first = 0; first < in.chunk_count(); first += per_piece)
            ranges.emplace_back(first, std::min(in.chunk_count(), first + per_piece));
    }
    if (ranges.empty()) ranges.emplace_back(0, 0);
    return ranges;
}

/// plan_pvtu over an open reader (mesh_jobs.h).
PvtuPlan plan_pieces(const TetsReader& in, const ExportOptions& o) {
    PvtuPlan plan;
    plan.chunks = piece_ranges(in, o.chunks_per_piece);
    const std::string stem = fs::path(o.output).stem().string();
    for (std::size_t p = 0; p < plan.chunks.size(); ++p) {
        char suffix[32];
        std::snprintf(suffix, sizeof suffix, "_%05llu.vtu", static_cast<unsigned long long>(p));
        plan.names.push_back(stem + suffix);
        std::uint64_t tets = 0;
        for (std::uint64_t k = plan.chunks[p].first; k < plan.chunks[p].second; ++k)
            tets += in.index()[k].tet_count;
        plan.tetrahedra.push_back(tets);
    }
    // The index's names are checked here, before any piece is written.
    plan.index =
        "<?xml version=\"1.0\"?>\n"
        "<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
        "<PUnstructuredGrid GhostLevel=\"0\">\n<PPointData>\n<PDataArray type=\"Int32\" Name=\"level\"/>\n";
    for (std::uint32_t a = 0; a < in.header().attribute_count; ++a)
        plan.index += "<PDataArray type=\"Float64\" Name=\"" + attribute_array_name(o.input, in.header(), a) + "\"/>\n";
    plan.index += "</PPointData>\n<PPoints>\n<PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n</PPoints>\n";
    for (const std::string& name : plan.names)
        plan.index += "<Piece Source=\"" + xml_attribute(name) + "\"/>\n";
    plan.index += "</PUnstructuredGrid>\n</VTKFile>\n";
    return plan;
}

/// write_pvtu_pieces over an open reader (mesh_jobs.h).
PvtuShare write_pieces(TetsReader& in, const ExportOptions& o, const PvtuPlan& plan, std::size_t first,
                            std::size_t end) {
    end = std::min(end, plan.chunks.size());
    first = std::min(first, end);
    PvtuShare share;
    share.report.threads = pipeline_threads(o.threads);
    share.report.pieces = end - first;
    share.pieces.resize(end - first);
    if (first == end) return share;
    const std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges(plan.chunks.begin() + first,
                                                                      plan.chunks.begin() + end);
    const fs::path directory = fs::path(o.output).parent_path();
    const auto piece_path = [&](std::size_t p) { return (directory / plan.names[first + p]).string(); };
    ProgressThrottle progress(o.progress, "export", ranges.back().second - ranges.front().first);
    spool_ranges(
        in, ranges,
        [&](std::size_t p) {
            return std::make_unique<Spools>(directory_of(o.output), piece_path(p), in.header().attribute_count);
        },
        [&](std::size_t p, Spools& sp) {
            share.report.points += sp.point_count;
            share.report.tetrahedra += sp.tet_count;
            write_vtu(piece_path(p), in.header(), sp, &share.pieces[p]);
        },
        share.report, progress, o.threads);
    progress.finish(0);
    return share;
}

}  // namespace

ExportReport export_mesh(const ExportOptions& o) {
    TetsReader in(o.input);
    const std::string ext = detail::lowercase_extension(o.output);
    if (ext != ".vtu" && ext != ".pvtu" && ext != ".msh" && ext != ".mesh")
        throw SettingError(o.output + ": unknown output format '" + ext +
                                    "' (expected .vtu, .pvtu, .msh or .mesh)");
    if (ext != ".pvtu") {
        ExportReport report;
        report.threads = pipeline_threads(o.threads);
        ProgressThrottle progress(o.progress, "export", in.chunk_count());
        spool_ranges(
            in, {{0, in.chunk_count()}},
            [&](std::size_t) { return std::make_unique<Spools>(directory_of(o.output), o.output, in.header().attribute_count); },
            [&](std::size_t, Spools& s) {
                report.points = s.point_count;
                report.tetrahedra = s.tet_count;
                if (ext == ".vtu") write_vtu(o.output, in.header(), s);
                if (ext == ".msh") write_msh(o.output, s);
                if (ext == ".mesh") write_medit(o.output, s);
            },
            report, progress, o.threads);
        progress.finish(0);
        return report;
    }
    // The pieces and the index appear together or not at all: every piece
    // stays a temporary until all are written, then the pieces get their
    // names, and the index last, so no reader ever sees an index whose
    // pieces are missing (a SIGKILL in the few milliseconds of renames can
    // leave complete pieces without their index, never the reverse).
    const PvtuPlan plan = plan_pieces(in, o);
    PvtuShare all = write_pieces(in, o, plan, 0, plan.names.size());
    const std::unique_ptr<AtomicOutputFile> index = write_pvtu_index(o, plan);
    for (const auto& piece : all.pieces)
        piece->commit();
    index->commit();
    return all.report;
}

PvtuPlan plan_pvtu(const ExportOptions& o) {
    return plan_pieces(TetsReader(o.input), o);
}

PvtuShare write_pvtu_pieces(const ExportOptions& o, const PvtuPlan& plan, std::size_t first, std::size_t end) {
    TetsReader in(o.input);
    return write_pieces(in, o, plan, first, end);
}

std::unique_ptr<AtomicOutputFile> write_pvtu_index(const ExportOptions& o, const PvtuPlan& plan) {
    Output out(o.output);
    out.text(plan.index);
    return out.release_uncommitted();
}

}  // namespace tetstream
