// tetstream export: a .tets file as an indexed mesh (.vtu, .pvtu, .vtkhdf,
// .msh, .mesh); see mesh_jobs.h.
//
// One pass over the chunks numbers the points (CrossChunkNumbering,
// vertex_numbering.h): each chunk's seam is found on every core, the
// numbering runs in file order (chunk_pipeline.h). Points,
// their data and the connectivity are spooled to temporary files next to the
// output, because each format wants each array (or section) contiguous and
// prefixed by its size; the output is then assembled from the spools into an
// AtomicOutputFile (atomic_file.h), under its name only when complete.
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <unordered_map>

#include "file_extension.h"
#include "spool.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/printable.h"
#include "tetstream/core/topology.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/progress.h"
#include "tetstream/stream/vertex_numbering.h"
#include "vtkhdf_file.h"
#include "xml_text.h"

namespace tetstream {
namespace {

namespace fs = std::filesystem;
using detail::Spool;
using detail::VtkHdfFile;
using detail::xml_attribute;

/// The output file (AtomicOutputFile: under its name only when committed).
class Output {
public:
    explicit Output(std::string path) : path_(path), file_(std::make_unique<AtomicOutputFile>(std::move(path))) {}
    const std::string& path() const { return path_; }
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
    std::string path_;
    std::unique_ptr<AtomicOutputFile> file_;
};

/// A tagged file's cells beside the tetrahedra: each one's region and
/// element, and the tagged triangles (the leaves' faces on tagged faces of
/// the input), each with its tag and the element of the leaf it bounds.
struct TagSpools {
    TagSpools(const std::string& directory, const std::string& output, std::size_t cell_values)
        : regions(directory, output + " (regions spool)"),
          elements(directory, output + " (elements spool)"),
          triangles(directory, output + " (triangles spool)"),
          triangle_tags(directory, output + " (triangle tags spool)"),
          triangle_elements(directory, output + " (triangle elements spool)") {
        for (std::size_t i = 0; i < cell_values; ++i) {
            const std::string which = " (cell value " + std::to_string(i);
            cells.push_back(std::make_unique<Spool>(directory, output + which + " spool)"));
            triangle_cells.push_back(std::make_unique<Spool>(directory, output + which + " of triangles spool)"));
        }
    }
    Spool regions, elements;                            ///< Int32, Int64 a tetrahedron
    Spool triangles, triangle_tags, triangle_elements;  ///< 3 x u64 point numbers, Int32, Int64 a triangle
    /// Cell value i (Float64) of each tetrahedron, and of each triangle
    /// (the leaf's it bounds, as its element).
    std::vector<std::unique_ptr<Spool>> cells, triangle_cells;
    std::uint64_t triangle_count = 0;
    bool any_untagged = false;  ///< a tetrahedron of region 0 (a .msh gives it a volume entity of its own)
};

/// Points, point data and connectivity of a chunk range, numbered.
struct Spools {
    /// Scratch files in `directory`, named after `output` in messages.
    Spools(const std::string& directory, const std::string& output, const TetsHeader& header)
        : points(directory, output + " (points spool)"),
          levels(directory, output + " (levels spool)"),
          connectivity(directory, output + " (cells spool)") {
        for (std::uint32_t a = 0; a < header.attribute_count; ++a)
            attribute.push_back(
                std::make_unique<Spool>(directory, output + " (attribute " + std::to_string(a) + " spool)"));
        if (header.tagged) tags = std::make_unique<TagSpools>(directory, output, header.cell_names.size());
    }
    Spool points, levels, connectivity;
    std::vector<std::unique_ptr<Spool>> attribute;
    std::unique_ptr<TagSpools> tags;  ///< tagged files only
    std::uint64_t point_count = 0, tet_count = 0;
};

/// Whether a leaf writes its face f, tagged and shared with a leaf of
/// another input tetrahedron (an interior surface): the two leaves see the
/// face's corners in opposite orders, so exactly one of them lists the
/// corners (outward, kTetFaceCorners) as an even permutation of their key
/// order. Exact, and independent of which chunk either leaf is in.
bool writes_shared_face(const ChunkData& c, const TetRecord& t, int f) {
    const auto& corner = kTetFaceCorners[f];
    const VertexKey& a = c.vertices[t.v[corner[0]]].key;
    const VertexKey& b = c.vertices[t.v[corner[1]]].key;
    const VertexKey& d = c.vertices[t.v[corner[2]]].key;
    const int inversions = int(b < a) + int(d < a) + int(d < b);
    return inversions % 2 == 0;
}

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
        if (s.tags) spool_tags(c, *s.tags);
    }

private:
    void spool_tags(const ChunkData& c, TagSpools& s) {
        regions_.clear();
        elements_.clear();
        triangles_.clear();
        triangle_tags_.clear();
        triangle_elements_.clear();
        const std::size_t values = s.cells.size();
        cells_.resize(values);
        triangle_cells_.resize(values);
        for (std::size_t v = 0; v < values; ++v) {
            cells_[v].clear();
            triangle_cells_[v].clear();
        }
        for (std::size_t i = 0; i < c.tets.size(); ++i) {
            const TetRecord& t = c.tets[i];
            const OriginTags tags = tags_of(c, i);
            regions_.push_back(static_cast<std::int32_t>(tags.region));
            s.any_untagged |= tags.region == 0;
            elements_.push_back(static_cast<std::int64_t>(tags.element));
            for (std::size_t v = 0; v < values; ++v)
                cells_[v].push_back(tags.cells[v]);
            for (int f = 0; f < 4; ++f) {
                if (!tags.faces[f] || (tags.twins >> f & 1u && !writes_shared_face(c, t, f))) continue;
                for (const std::uint8_t corner : kTetFaceCorners[f])
                    triangles_.push_back(global_[t.v[corner]]);
                triangle_tags_.push_back(static_cast<std::int32_t>(tags.faces[f]));
                triangle_elements_.push_back(static_cast<std::int64_t>(tags.element));
                for (std::size_t v = 0; v < values; ++v)
                    triangle_cells_[v].push_back(tags.cells[v]);
            }
        }
        for (std::size_t v = 0; v < values; ++v) {
            s.cells[v]->write(cells_[v].data(), cells_[v].size() * 8);
            s.triangle_cells[v]->write(triangle_cells_[v].data(), triangle_cells_[v].size() * 8);
        }
        s.regions.write(regions_.data(), regions_.size() * 4);
        s.elements.write(elements_.data(), elements_.size() * 8);
        s.triangles.write(triangles_.data(), triangles_.size() * 8);
        s.triangle_tags.write(triangle_tags_.data(), triangle_tags_.size() * 4);
        s.triangle_elements.write(triangle_elements_.data(), triangle_elements_.size() * 8);
        s.triangle_count += triangle_tags_.size();
    }

    std::vector<std::int32_t> regions_, triangle_tags_;
    std::vector<std::int64_t> elements_, triangle_elements_;
    std::vector<std::uint64_t> triangles_;
    std::vector<std::uint64_t> global_, connectivity_;
    std::vector<double> points_;
    std::vector<std::int32_t> levels_;
    std::vector<std::vector<double>> attributes_;
    std::vector<std::vector<double>> cells_, triangle_cells_;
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

/// The point-data name of attribute `a` ("attributeA" if it has none).
/// "level" is export's own array; two arrays of one name would hide one of
/// them.
std::string attribute_name(const std::string& file, const TetsHeader& header, std::uint32_t a) {
    const std::string& name = header.attribute_names[a];
    if (name == "level")
        throw FormatError(file + ": attribute " + std::to_string(a) +
                          " is named 'level', the name of the leaves' level array export writes");
    for (std::uint32_t b = 0; b < a; ++b)
        if (!name.empty() && header.attribute_names[b] == name)
            throw FormatError(file + ": attributes " + std::to_string(b) + " and " + std::to_string(a) +
                              " are both named '" + printable(name) + "'");
    return name.empty() ? "attribute" + std::to_string(a) : name;
}

/// The same, escaped for XML.
std::string attribute_array_name(const std::string& file, const TetsHeader& header, std::uint32_t a) {
    return xml_attribute(attribute_name(file, header, a));
}

/// The cell-data name of cell value v: its own, unless it is one of the
/// arrays export writes beside it.
std::string cell_value_name(const std::string& file, const TetsHeader& header, std::size_t v) {
    const std::string& name = header.cell_names[v];
    if (name == "region" || name == "element")
        throw FormatError(file + ": cell value " + std::to_string(v) + " is named '" + name +
                          "', the name of a cell array export writes");
    return name;
}

/// The same, escaped for XML.
std::string cell_value_array_name(const std::string& file, const TetsHeader& header, std::size_t v) {
    return xml_attribute(cell_value_name(file, header, v));
}

/// Writes `count` values of `value(i)` (T) to `out`, a block at a time.
template <class T, class Out, class Value>
void write_sequence(Out& out, std::uint64_t count, Value&& value) {
    std::vector<T> buf;
    for (std::uint64_t i = 0; i < count;) {
        buf.clear();
        for (; i < count && buf.size() < (1u << 16); ++i)
            buf.push_back(value(i));
        out(buf.data(), buf.size() * sizeof(T));
    }
}

/// Writes a .vtu file; commits it unless `uncommitted` is given, which then
/// receives it written but not yet under its name (a .pvtu's piece).
void write_vtu(const std::string& path, const TetsHeader& header, Spools& s,
               std::unique_ptr<AtomicOutputFile>* uncommitted = nullptr) {
    // A tagged file's tagged triangles follow its tetrahedra as cells of
    // their own (VTK_TRIANGLE), with the cell arrays region and element.
    TagSpools* tags = s.tags.get();
    const std::uint64_t triangles = tags ? tags->triangle_count : 0;
    const std::uint64_t cell_count = s.tet_count + triangles;
    enum class Part { point_data, points, cells, cell_data };
    struct Array {
        std::string name, type;
        int components;
        std::uint64_t bytes;
        Part part;
        std::function<void(Output&)> write;
    };
    std::vector<Array> arrays;
    arrays.push_back({"Points", "Float64", 3, s.points.bytes(), Part::points, [&](Output& o) { s.points.copy_to(o); }});
    arrays.push_back({"connectivity", "Int64", 1, s.connectivity.bytes() + (tags ? tags->triangles.bytes() : 0),
                      Part::cells, [&](Output& o) {
                          s.connectivity.copy_to(o);
                          if (tags) tags->triangles.copy_to(o);
                      }});
    arrays.push_back({"offsets", "Int64", 1, cell_count * 8, Part::cells, [&](Output& o) {
                          write_sequence<std::int64_t>(o, cell_count, [&](std::uint64_t c) {
                              return static_cast<std::int64_t>(
                                  c < s.tet_count ? 4 * (c + 1) : 4 * s.tet_count + 3 * (c + 1 - s.tet_count));
                          });
                      }});
    arrays.push_back({"types", "UInt8", 1, cell_count, Part::cells, [&](Output& o) {
                          write_sequence<std::uint8_t>(o, cell_count, [&](std::uint64_t c) {
                              return std::uint8_t(c < s.tet_count ? 10 : 5);  // VTK_TETRA, VTK_TRIANGLE
                          });
                      }});
    arrays.push_back(
        {"level", "Int32", 1, s.levels.bytes(), Part::point_data, [&](Output& o) { s.levels.copy_to(o); }});
    for (std::uint32_t a = 0; a < header.attribute_count; ++a)
        arrays.push_back({attribute_array_name(path, header, a), "Float64", 1, s.attribute[a]->bytes(),
                          Part::point_data, [&s, a](Output& o) { s.attribute[a]->copy_to(o); }});
    if (tags) {
        arrays.push_back({"region", "Int32", 1, 4 * cell_count, Part::cell_data, [tags](Output& o) {
                              tags->regions.copy_to(o);
                              tags->triangle_tags.copy_to(o);
                          }});
        arrays.push_back({"element", "Int64", 1, 8 * cell_count, Part::cell_data, [tags](Output& o) {
                              tags->elements.copy_to(o);
                              tags->triangle_elements.copy_to(o);
                          }});
        for (std::size_t v = 0; v < tags->cells.size(); ++v)
            arrays.push_back({cell_value_array_name(path, header, v), "Float64", 1, 8 * cell_count, Part::cell_data,
                              [tags, v](Output& o) {
                                  tags->cells[v]->copy_to(o);
                                  tags->triangle_cells[v]->copy_to(o);
                              }});
    }
    std::vector<std::uint64_t> offset(arrays.size());
    std::uint64_t at = 0;
    for (std::size_t i = 0; i < arrays.size(); ++i) {
        offset[i] = at;
        at += 8 + arrays[i].bytes;
    }
    auto section = [&](Part part) {
        std::string text;
        for (std::size_t i = 0; i < arrays.size(); ++i) {
            const Array& a = arrays[i];
            if (a.part == part)
                text += "<DataArray type=\"" + a.type + "\" Name=\"" + a.name + "\" NumberOfComponents=\"" +
                        std::to_string(a.components) + "\" format=\"appended\" offset=\"" + std::to_string(offset[i]) +
                        "\"/>\n";
        }
        return text;
    };
    const std::string xml =
        "<?xml version=\"1.0\"?>\n"
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
        "<UnstructuredGrid>\n<Piece NumberOfPoints=\"" +
        std::to_string(s.point_count) + "\" NumberOfCells=\"" + std::to_string(cell_count) + "\">\n<PointData>\n" +
        section(Part::point_data) + "</PointData>\n" +
        (tags ? "<CellData>\n" + section(Part::cell_data) + "</CellData>\n" : std::string()) + "<Points>\n" +
        section(Part::points) + "</Points>\n<Cells>\n" + section(Part::cells) +
        "</Cells>\n</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_";
    Output out(path);
    out.text(xml);
    for (const Array& a : arrays) {
        out.put<std::uint64_t>(a.bytes);
        a.write(out);
    }
    out.text("\n</AppendedData>\n</VTKFile>\n");
    if (uncommitted)
        *uncommitted = out.release_uncommitted();
    else
        out.commit();
}

// --- Gmsh MSH 4.1 binary ------------------------------------------------------

/// Runs of equal values in a spool of T (Int32, or Float64 entities):
/// each(value, length), in order.
template <class T = std::int32_t, class Each>
void for_each_run(Spool& values, Each&& each) {
    T value = 0;
    std::uint64_t length = 0;
    values.for_each_block<T>([&](const T* v, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) {
            if (length && v[i] == value) {
                ++length;
                continue;
            }
            if (length) each(value, length);
            value = v[i];
            length = 1;
        }
    });
    if (length) each(value, length);
}

/// A tagged file's Gmsh model: a surface entity per boundary tag, its
/// physical group, and volume entities either those the cell value
/// kGmshEntityCellValue gives (an import of a .msh: its entities), each
/// in its region's physical group, or one per region (the untagged
/// tetrahedra, if any, in one of their own, in none).
struct GmshModel {
    std::vector<std::int32_t> surfaces;                          ///< entity tags = physical tags
    std::vector<std::pair<std::int32_t, std::int32_t>> volumes;  ///< (entity tag, physical tag or 0)
    std::int32_t untagged = 0;         ///< by region: the volume entity of region 0, 0 if none is needed
    std::ptrdiff_t entity_value = -1;  ///< the cell value that gives the entities, -1: by region
    std::int32_t volume_of(std::int32_t region) const { return region ? region : untagged; }
};

/// The volume entities (tag, region) the cell value `v` gives, where each
/// value is a whole number from 1 to 2^31 - 1 in one region, as an
/// import of a .msh gives them; empty where they are not (a value of
/// another source), or more than a model has (then export writes the
/// value as $ElementData, and entities by region).
std::vector<std::pair<std::int32_t, std::int32_t>> value_entities(Spool& values, Spool& regions) {
    constexpr std::size_t kMaxEntities = 1 << 16;
    std::map<std::int32_t, std::int32_t> region_of;
    std::vector<std::int32_t> region;
    bool valid = true;
    regions.rewind();
    values.for_each_block<double>([&](const double* v, std::size_t n) {
        region.resize(n);
        regions.read(region.data(), n * 4);
        for (std::size_t i = 0; i < n && valid; ++i) {
            valid = v[i] >= 1 && v[i] <= 0x7FFFFFFF && v[i] == std::floor(v[i]);
            if (valid) {
                const auto it = region_of.try_emplace(static_cast<std::int32_t>(v[i]), region[i]).first;
                valid = it->second == region[i] && region_of.size() <= kMaxEntities;
            }
        }
    });
    if (!valid) return {};
    return {region_of.begin(), region_of.end()};
}

GmshModel gmsh_model(const TetsHeader& header, TagSpools& tags) {
    GmshModel model;
    for (const TagName& n : header.tag_names)
        if (n.dimension == 2) model.surfaces.push_back(static_cast<std::int32_t>(n.tag));
    const auto named = std::find(header.cell_names.begin(), header.cell_names.end(), kGmshEntityCellValue);
    if (named != header.cell_names.end()) {
        const auto v = named - header.cell_names.begin();
        model.volumes = value_entities(*tags.cells[std::size_t(v)], tags.regions);
        if (!model.volumes.empty()) {
            model.entity_value = v;
            return model;
        }
    }
    for (const TagName& n : header.tag_names)
        if (n.dimension == 3) {
            const auto tag = static_cast<std::int32_t>(n.tag);
            model.volumes.push_back({tag, tag});
        }
    if (tags.any_untagged) {
        model.untagged = 1;  // the least positive tag no region has
        for (const auto& v : model.volumes)
            if (v.first == model.untagged) ++model.untagged;
        model.volumes.push_back({model.untagged, 0});
    }
    return model;
}

void write_gmsh_model(Output& out, const TetsHeader& header, const TetsSummary& box, const GmshModel& model) {
    std::string names;
    std::size_t named = 0;
    for (const TagName& n : header.tag_names)
        if (!n.name.empty()) {
            std::string name = n.name;  // a name ends at a double quote in Gmsh's files
            std::replace(name.begin(), name.end(), '"', '\'');
            names += std::to_string(n.dimension) + " " + std::to_string(n.tag) + " \"" + name + "\"\n";
            ++named;
        }
    if (named) out.text("$PhysicalNames\n" + std::to_string(named) + "\n" + names + "$EndPhysicalNames\n");
    out.text("$Entities\n");
    for (std::uint64_t v : {std::uint64_t(0), std::uint64_t(0), std::uint64_t(model.surfaces.size()),
                            std::uint64_t(model.volumes.size())})
        out.put(v);
    auto entity = [&](std::int32_t tag, std::int32_t physical) {
        out.put<std::int32_t>(tag);
        for (const double c : box.bbox_min)
            out.put(c);
        for (const double c : box.bbox_max)
            out.put(c);
        out.put<std::uint64_t>(physical ? 1 : 0);
        if (physical) out.put<std::int32_t>(physical);
        out.put<std::uint64_t>(0);  // no bounding entities
    };
    for (const std::int32_t tag : model.surfaces)
        entity(tag, tag);
    for (const auto& [tag, physical] : model.volumes)
        entity(tag, physical);
    out.text("\n$EndEntities\n");
}

/// A tagged file's elements: the tetrahedra in blocks of one entity each
/// (runs of the entities' cell value spool, or of the region spool), then
/// the tagged triangles by tag.
void write_tagged_elements(Output& out, Spools& s, const GmshModel& model) {
    TagSpools& tags = *s.tags;
    Spool* entities = model.entity_value < 0 ? nullptr : tags.cells[std::size_t(model.entity_value)].get();
    std::uint64_t blocks = 0;
    if (entities)
        for_each_run<double>(*entities, [&](double, std::uint64_t) { ++blocks; });
    else
        for_each_run(tags.regions, [&](std::int32_t, std::uint64_t) { ++blocks; });
    for_each_run(tags.triangle_tags, [&](std::int32_t, std::uint64_t) { ++blocks; });
    const std::uint64_t total = s.tet_count + tags.triangle_count;
    for (std::uint64_t v : {blocks, total, std::uint64_t(total ? 1 : 0), total})
        out.put(v);
    std::uint64_t tag = 0;
    std::vector<std::uint64_t> ids, row;
    auto block = [&](Spool& connectivity, std::int32_t dim, std::int32_t entity, std::int32_t type, int corners,
                     std::uint64_t n) {
        out.put<std::int32_t>(dim);
        out.put<std::int32_t>(entity);
        out.put<std::int32_t>(type);
        out.put<std::uint64_t>(n);
        for (std::uint64_t done = 0; done < n;) {
            const std::size_t m = static_cast<std::size_t>(std::min<std::uint64_t>(n - done, 1u << 14));
            ids.resize(m * corners);
            connectivity.read(ids.data(), ids.size() * 8);
            row.clear();
            for (std::size_t e = 0; e < m; ++e) {
                row.push_back(++tag);
                for (int k = 0; k < corners; ++k)
                    row.push_back(ids[e * corners + k] + 1);
            }
            out(row.data(), row.size() * 8);
            done += m;
        }
    };
    // Each run of the tag spool is a block, its rows read from the
    // connectivity spool in step (another file).
    s.connectivity.rewind();
    if (entities)
        for_each_run<double>(*entities, [&](double entity, std::uint64_t n) {
            block(s.connectivity, 3, static_cast<std::int32_t>(entity), 4, 4, n);
        });
    else
        for_each_run(tags.regions, [&](std::int32_t region, std::uint64_t n) {
            block(s.connectivity, 3, model.volume_of(region), 4, 4, n);
        });
    tags.triangles.rewind();
    for_each_run(tags.triangle_tags, [&](std::int32_t t, std::uint64_t n) { block(tags.triangles, 2, t, 2, 3, n); });
}

/// A $NodeData or $ElementData section (binary, `section` without its $):
/// `name`'s value at each of the `count` nodes or elements, numbered 1..
/// in order, read from `spools` one after the other as T.
template <class T>
void write_data_section(Output& out, const std::string& section, const std::string& name, std::uint64_t count,
                        std::initializer_list<Spool*> spools) {
    std::string quoted = name;  // a name ends at a double quote in Gmsh's files
    std::replace(quoted.begin(), quoted.end(), '"', '\'');
    out.text("$" + section + "\n1\n\"" + quoted + "\"\n1\n0.0\n3\n0\n1\n" + std::to_string(count) + "\n");
    std::int32_t tag = 0;
    std::vector<unsigned char> row;
    for (Spool* spool : spools)
        spool->for_each_block<T>([&](const T* values, std::size_t n) {
            row.resize(n * 12);
            for (std::size_t i = 0; i < n; ++i) {
                const std::int32_t t = ++tag;
                const double v = static_cast<double>(values[i]);
                std::memcpy(row.data() + 12 * i, &t, 4);
                std::memcpy(row.data() + 12 * i + 4, &v, 8);
            }
            out(row.data(), row.size());
        });
    out.text("\n$End" + section + "\n");
}

/// The level and every attribute as $NodeData, so that gmsh users keep
/// them (and import reads them back). Gmsh numbers a data section's nodes
/// with 32-bit ints: a mesh of more points writes none.
void write_point_data(Output& out, const TetsHeader& header, Spools& s) {
    if (s.point_count > 0x7FFFFFFFu) return;
    write_data_section<std::int32_t>(out, "NodeData", "level", s.point_count, {&s.levels});
    for (std::uint32_t a = 0; a < header.attribute_count; ++a)
        write_data_section<double>(out, "NodeData", attribute_name(out.path(), header, a), s.point_count,
                                   {s.attribute[a].get()});
}

/// A tagged file's input element of every tetrahedron and tagged triangle
/// as $ElementData "element" (the old-to-new map, which import reads
/// back), then each cell value but the entities as $ElementData of its
/// name, in the order $Elements numbers them; none past 2^31 - 1 elements.
void write_element_data(Output& out, const TetsHeader& header, const GmshModel& model, Spools& s) {
    if (!s.tags) return;
    TagSpools& tags = *s.tags;
    const std::uint64_t count = s.tet_count + tags.triangle_count;
    if (count > 0x7FFFFFFFu) return;
    write_data_section<std::int64_t>(out, "ElementData", "element", count, {&tags.elements, &tags.triangle_elements});
    for (std::size_t v = 0; v < tags.cells.size(); ++v)
        if (std::ptrdiff_t(v) != model.entity_value)
            write_data_section<double>(out, "ElementData", cell_value_name(out.path(), header, v), count,
                                       {tags.cells[v].get(), tags.triangle_cells[v].get()});
}

void write_msh(const std::string& path, const TetsHeader& header, const TetsSummary& box, Spools& s) {
    Output out(path);
    out.text("$MeshFormat\n4.1 1 8\n");
    out.put<std::int32_t>(1);
    out.text("\n$EndMeshFormat\n");
    GmshModel model;
    if (s.tags) {
        model = gmsh_model(header, *s.tags);
        write_gmsh_model(out, header, box, model);
    }
    out.text("$Nodes\n");
    const std::uint64_t n = s.point_count, m = s.tet_count;
    for (std::uint64_t v : {std::uint64_t(1), n, std::uint64_t(n ? 1 : 0), n})
        out.put(v);
    out.put<std::int32_t>(3);  // entity dimension
    out.put<std::int32_t>(model.volumes.empty() ? 1 : model.volumes.front().first);
    out.put<std::int32_t>(0);  // not parametric
    out.put<std::uint64_t>(n);
    write_sequence<std::uint64_t>(out, n, [](std::uint64_t t) { return t + 1; });
    s.points.copy_to(out);
    out.text("\n$EndNodes\n$Elements\n");
    if (s.tags) {
        write_tagged_elements(out, s, model);
        out.text("\n$EndElements\n");
        write_point_data(out, header, s);
        write_element_data(out, header, model, s);
        out.commit();
        return;
    }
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
    write_point_data(out, header, s);
    out.commit();
}

// --- MEDIT .mesh ASCII --------------------------------------------------------

/// Rows of `corners` point numbers (1-based) from `connectivity`, each
/// ended by its reference: the next value of `refs` (Int32), or 1.
void write_medit_rows(Output& out, Spool& connectivity, int corners, Spool* refs) {
    connectivity.rewind();
    if (refs) refs->rewind();
    std::vector<std::uint64_t> ids(std::size_t(corners) << 14);
    std::vector<std::int32_t> ref(std::size_t(1) << 14, 1);
    std::string text;
    for (std::uint64_t left = connectivity.bytes() / (8 * std::uint64_t(corners)); left;) {
        const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, ref.size()));
        connectivity.read(ids.data(), n * corners * 8);
        if (refs) refs->read(ref.data(), n * 4);
        text.clear();
        for (std::size_t e = 0; e < n; ++e) {
            for (int k = 0; k < corners; ++k) {
                text += std::to_string(ids[e * corners + k] + 1);
                text += ' ';
            }
            text += std::to_string(ref[e]);
            text += '\n';
        }
        out.text(text);
        left -= n;
    }
}

void write_medit(const std::string& path, Spools& s) {
    Output out(path);
    out.text(std::string(kMeditLevelsComment) + "MeshVersionFormatted 2\nDimension 3\nVertices\n" +
             std::to_string(s.point_count) + "\n");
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
    // A tagged file's regions are the tetrahedra's references, its tagged
    // triangles a Triangles section with their tags; an untagged file's
    // tetrahedra all have reference 1.
    out.text("Tetrahedra\n" + std::to_string(s.tet_count) + "\n");
    write_medit_rows(out, s.connectivity, 4, s.tags ? &s.tags->regions : nullptr);
    if (s.tags && s.tags->triangle_count) {
        out.text("Triangles\n" + std::to_string(s.tags->triangle_count) + "\n");
        write_medit_rows(out, s.tags->triangles, 3, &s.tags->triangle_tags);
    }
    out.text("End\n");
    out.commit();
}

// --- VTKHDF (HDF5), a partition a piece ---------------------------------------

/// The datasets of a VTKHDF export (vtkhdf_file.h), created empty.
struct VtkHdfArrays {
    /// `tets` sizes the datasets' chunks (a leaf has about 1/5 of a point).
    VtkHdfArrays(VtkHdfFile& f, const std::string& input, const TetsHeader& header, std::uint64_t partitions,
                 std::uint64_t tets) {
        using T = VtkHdfFile::Type;
        point_counts = f.add_dataset("", "NumberOfPoints", T::i64, 1, partitions);
        cell_counts = f.add_dataset("", "NumberOfCells", T::i64, 1, partitions);
        connectivity_counts = f.add_dataset("", "NumberOfConnectivityIds", T::i64, 1, partitions);
        points = f.add_dataset("", "Points", T::f64, 3, tets / 4);
        types = f.add_dataset("", "Types", T::u8, 1, tets);
        offsets = f.add_dataset("", "Offsets", T::i64, 1, tets);
        connectivity = f.add_dataset("", "Connectivity", T::i64, 1, 4 * tets);
        level = f.add_dataset("PointData", "level", T::i32, 1, tets / 4);
        for (std::uint32_t a = 0; a < header.attribute_count; ++a)
            attributes.push_back(f.add_dataset("PointData", attribute_name(input, header, a), T::f64, 1, tets / 4));
        if (header.tagged) {
            region = f.add_dataset("CellData", "region", T::i32, 1, tets);
            element = f.add_dataset("CellData", "element", T::i64, 1, tets);
            for (std::size_t v = 0; v < header.cell_names.size(); ++v)
                cells.push_back(f.add_dataset("CellData", cell_value_name(input, header, v), T::f64, 1, tets));
        }
    }
    std::size_t point_counts, cell_counts, connectivity_counts, points, types, offsets, connectivity, level;
    std::vector<std::size_t> attributes, cells;
    std::size_t region = 0, element = 0;  ///< tagged files only
};

/// Appends a spool of T values to dataset d.
template <class T>
void append_spool(VtkHdfFile& f, std::size_t d, Spool& spool) {
    spool.for_each_block<T>([&](const T* values, std::size_t n) { f.append(d, values, n); });
}

/// Appends one partition: a piece's spools, numbered from 0 (the same
/// cells as its .vtu: the tetrahedra, then a tagged file's triangles).
void append_partition(VtkHdfFile& f, const VtkHdfArrays& a, Spools& s) {
    TagSpools* tags = s.tags.get();
    const std::uint64_t tets = s.tet_count, cells = tets + (tags ? tags->triangle_count : 0);
    const std::int64_t counts[3] = {static_cast<std::int64_t>(s.point_count), static_cast<std::int64_t>(cells),
                                    static_cast<std::int64_t>(4 * tets + 3 * (cells - tets))};
    f.append(a.point_counts, &counts[0], 1);
    f.append(a.cell_counts, &counts[1], 1);
    f.append(a.connectivity_counts, &counts[2], 1);
    append_spool<std::array<double, 3>>(f, a.points, s.points);
    // Point numbers are below 2^63: their bits are the same as Int64.
    append_spool<std::int64_t>(f, a.connectivity, s.connectivity);
    if (tags) append_spool<std::int64_t>(f, a.connectivity, tags->triangles);
    const auto to = [&](std::size_t d, std::size_t size) {
        return [&f, d, size](const void* data, std::size_t bytes) { f.append(d, data, bytes / size); };
    };
    auto offsets = to(a.offsets, 8);
    write_sequence<std::int64_t>(offsets, cells + 1, [&](std::uint64_t c) {
        return static_cast<std::int64_t>(c <= tets ? 4 * c : 4 * tets + 3 * (c - tets));
    });
    auto types = to(a.types, 1);
    write_sequence<std::uint8_t>(types, cells, [&](std::uint64_t c) {
        return std::uint8_t(c < tets ? 10 : 5);  // VTK_TETRA, VTK_TRIANGLE
    });
    append_spool<std::int32_t>(f, a.level, s.levels);
    for (std::size_t i = 0; i < a.attributes.size(); ++i)
        append_spool<double>(f, a.attributes[i], *s.attribute[i]);
    if (!tags) return;
    append_spool<std::int32_t>(f, a.region, tags->regions);
    append_spool<std::int32_t>(f, a.region, tags->triangle_tags);
    append_spool<std::int64_t>(f, a.element, tags->elements);
    append_spool<std::int64_t>(f, a.element, tags->triangle_elements);
    for (std::size_t v = 0; v < a.cells.size(); ++v) {
        append_spool<double>(f, a.cells[v], *tags->cells[v]);
        append_spool<double>(f, a.cells[v], *tags->triangle_cells[v]);
    }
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
    plan.index += "</PPointData>\n";
    if (in.header().tagged) {
        plan.index +=
            "<PCellData>\n<PDataArray type=\"Int32\" Name=\"region\"/>\n"
            "<PDataArray type=\"Int64\" Name=\"element\"/>\n";
        for (std::size_t v = 0; v < in.header().cell_names.size(); ++v)
            plan.index +=
                "<PDataArray type=\"Float64\" Name=\"" + cell_value_array_name(o.input, in.header(), v) + "\"/>\n";
        plan.index += "</PCellData>\n";
    }
    plan.index += "<PPoints>\n<PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n</PPoints>\n";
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
        [&](std::size_t p) { return std::make_unique<Spools>(directory_of(o.output), piece_path(p), in.header()); },
        [&](std::size_t p, Spools& sp) {
            share.report.points += sp.point_count;
            share.report.tetrahedra += sp.tet_count;
            write_vtu(piece_path(p), in.header(), sp, &share.pieces[p]);
        },
        share.report, progress, o.threads);
    progress.finish(0);
    return share;
}

/// export_mesh to .vtkhdf: the pieces a .pvtu would have, each a partition,
/// appended as its last chunk is spooled. HDF5 writes the temporary by
/// path; it gets the output's name once the file is closed.
ExportReport export_vtkhdf(TetsReader& in, const ExportOptions& o) {
    const std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges = piece_ranges(in, o.chunks_per_piece);
    ExportReport report;
    report.threads = pipeline_threads(o.threads);
    report.pieces = ranges.size();
    AtomicOutputFile output(o.output);
    output.close_for_path_writer();
    VtkHdfFile file(output.temporary(), o.output);
    const VtkHdfArrays arrays(file, o.input, in.header(), ranges.size(), in.summary().tet_count);
    ProgressThrottle progress(o.progress, "export", in.chunk_count());
    spool_ranges(
        in, ranges,
        [&](std::size_t) { return std::make_unique<Spools>(directory_of(o.output), o.output, in.header()); },
        [&](std::size_t, Spools& s) {
            report.points += s.point_count;
            report.tetrahedra += s.tet_count;
            append_partition(file, arrays, s);
        },
        report, progress, o.threads);
    progress.finish(0);
    file.close();
    output.commit();
    return report;
}

}  // namespace

ExportReport export_mesh(const ExportOptions& o) {
    TetsReader in(o.input);
    const std::string ext = detail::lowercase_extension(o.output);
    if (ext != ".vtu" && ext != ".pvtu" && ext != ".vtkhdf" && ext != ".msh" && ext != ".mesh")
        throw SettingError(o.output + ": unknown output format '" + ext +
                           "' (expected .vtu, .pvtu, .vtkhdf, .msh or .mesh)");
    if (ext == ".vtkhdf") return export_vtkhdf(in, o);
    if (ext != ".pvtu") {
        ExportReport report;
        report.threads = pipeline_threads(o.threads);
        ProgressThrottle progress(o.progress, "export", in.chunk_count());
        spool_ranges(
            in, {{0, in.chunk_count()}},
            [&](std::size_t) { return std::make_unique<Spools>(directory_of(o.output), o.output, in.header()); },
            [&](std::size_t, Spools& s) {
                report.points = s.point_count;
                report.tetrahedra = s.tet_count;
                if (ext == ".vtu") write_vtu(o.output, in.header(), s);
                if (ext == ".msh") write_msh(o.output, in.header(), in.summary(), s);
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
