// tetstream — the file-level jobs besides refine: generate, import, export,
// verify, describe. Each reads and writes .tets files through
// tets_file.h, in memory bounded by a chunk (import: by the input mesh, see
// below), and throws FormatError / IoError / SettingError with the
// file and the place in the message.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/progress.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {

// --- gen box ---------------------------------------------------------------

struct GenBoxOptions {
    std::array<std::uint32_t, 3> cells{10, 10, 10};
    double jitter = 0.0;  ///< cell sizes, [0, 0.15]
    std::uint64_t seed = 1;
    std::uint64_t chunk_tets = 24576;  ///< target tetrahedra per chunk (bricks of cells)
    std::string output;
    std::string generator;
    ProgressCallback progress;             ///< empty: silent (progress.h)
};

/// A box of Kuhn tetrahedra (KuhnBox), written brick by brick as it is
/// generated: memory holds one chunk.
TetsSummary gen_box(const GenBoxOptions& options);

// --- import ----------------------------------------------------------------

struct ImportOptions {
    std::string input;   ///< .msh (Gmsh 4.1 / 2.2, ASCII or binary), .mesh (MEDIT ASCII), .vtu (ASCII, base64 or raw;
                         ///< zlib or none), legacy .vtk (2.0 to 5.1, ASCII or binary), TetGen's STEM.ele or
                         ///< STEM.node (with STEM.node, .ele and .face)
    std::string output;  ///< .tets
    std::uint64_t chunk_tets = 24576;
    std::string generator;
    ProgressCallback progress;             ///< empty: silent (progress.h)
    /// 0: the mesh is read into memory. Otherwise the import holds about
    /// this many bytes (at least 1 MiB), plus two bits a node and one chunk,
    /// whatever the mesh's size, and writes the same file: binary Gmsh MSH
    /// 4.1 with consecutive node tags (import_bounded.cpp); scratch files
    /// beside the output.
    std::uint64_t memory_bytes = 0;
};

/// The cell value import carries each tetrahedron's Gmsh elementary
/// entity in (meshio's name for it), and export writes to .msh as the
/// entities.
inline constexpr const char* kGmshEntityCellValue = "gmsh:geometrical";

struct ImportReport {
    std::uint64_t nodes = 0;     ///< read from the file
    std::uint64_t vertices = 0;  ///< used by tetrahedra (written)
    std::uint64_t tetrahedra = 0;
    std::uint64_t reoriented = 0;               ///< negatively oriented in the file, flipped
    std::uint64_t other_cells = 0;              ///< cells that are not 4-node tetrahedra, skipped
    std::vector<std::string> other_cell_kinds;  ///< "type 2 (triangle): 1234", ...
    /// Second- and higher-order tetrahedra and tagged triangles, kept by
    /// their corners (their other nodes dropped: the leaves are linear).
    std::uint64_t high_order_cells = 0;
    std::vector<std::string> high_order_kinds;  ///< "gmsh type 11 (tetrahedron10): 1443", ...
    std::uint64_t regions = 0;                  ///< region tags used or named (dimension 3)
    std::uint64_t boundaries = 0;               ///< boundary tags used or named (dimension 2)
    std::uint64_t boundary_triangles = 0;       ///< tagged triangles found on tetrahedra's faces
    std::uint64_t unmatched_triangles = 0;      ///< tagged triangles on no tetrahedron's face: dropped
    std::uint64_t duplicate_triangles = 0;      ///< a tagged triangle given again: the first tag kept
    std::vector<std::string> fields;            ///< point data carried: the vertices' attributes
    std::vector<std::string> dropped_fields;    ///< point data beyond what a vertex holds (4 values)
    /// Cell data carried: the tetrahedra's cell values (TetsHeader::cell_names),
    /// a vector as NAME.x, NAME.y, NAME.z.
    std::vector<std::string> cell_values;
    /// Cell arrays and $ElementData not carried: beyond the values a cell
    /// holds (8), not of 1 or 3 components, or of a type not read.
    std::vector<std::string> dropped_cell_data;
    bool levels = false;                        ///< the file gave the vertices' levels
    TetsSummary summary;
};

/// Reads the whole mesh (24 bytes a node, 32 a tetrahedron), orders the
/// tetrahedra along a Hilbert curve through their centroids and cuts the
/// sequence into chunks: spatially coherent chunks keep the vertices shared
/// between chunks few. The output is tagged (format 3): every tetrahedron
/// keeps its element number (the file's: Gmsh's element tag, MEDIT's
/// 1-based index, the .vtu cell index or its `element` array), region
/// (Gmsh's physical volume, MEDIT's reference, a .vtu cell array `region`,
/// `gmsh:physical`, `medit:ref` or `CellEntityIds`) and cell values (a
/// .vtu's other cell arrays, a .msh's elementary entity as
/// kGmshEntityCellValue and its $ElementData), and each face the tag
/// of a tagged triangle on it (physical surfaces, MEDIT triangle
/// references, the same .vtu arrays on triangles), with Gmsh's physical
/// names. A degenerate tetrahedron, a node index out of range, a
/// non-finite coordinate or a malformed file is an error naming the file
/// and the line or byte.
ImportReport import_mesh(const ImportOptions& options);

/// The files import_mesh reads for `input`: itself, or for TetGen's STEM.ele
/// or STEM.node, STEM.node, STEM.ele and STEM.face where there is one.
std::vector<std::string> import_input_files(const std::string& input);

// --- export ----------------------------------------------------------------

/// The first line of a .mesh that export writes: its vertex references are
/// the vertices' levels, which import then reads back (another file's
/// references are labels, and ignored).
inline constexpr const char* kMeditLevelsComment = "# tetstream: vertex references are levels\n";

struct ExportOptions {
    std::string input;                    ///< .tets
    std::string output;                   ///< .vtu, .pvtu, .vtkhdf, .msh (Gmsh 4.1 binary), .mesh (MEDIT ASCII)
    std::uint64_t chunks_per_piece = 64;  ///< .pvtu, .vtkhdf: chunks per piece (partition)
    ProgressCallback progress;             ///< empty: silent (progress.h)
    unsigned threads = 0;                  ///< 0: every core (chunk_pipeline.h)
};

struct ExportReport {
    std::uint64_t points = 0;
    std::uint64_t tetrahedra = 0;
    std::uint64_t shared_points = 0;  ///< points found again in a later chunk (deduplicated)
    std::uint64_t pieces = 1;
    std::uint64_t peak_boundary_map = 0;  ///< entries of the cross-chunk vertex map at its largest
    unsigned threads = 0;                 ///< the pipeline ran on
};

/// A conforming indexed mesh with shared vertices, deduplicated by canonical
/// key. Only a vertex on a face that is unmatched inside its chunk can be
/// shared with another chunk, so only those enter the cross-chunk map:
/// memory grows with the chunk-boundary surface, never with the volume.
ExportReport export_mesh(const ExportOptions& options);

/// A .pvtu export in shares of its pieces (the MPI driver's: a share a
/// rank). The plan: each piece's chunks (a dataset's parts, or
/// chunks_per_piece chunks of a file) and its file name beside the index.
struct PvtuPlan {
    std::vector<std::pair<std::uint64_t, std::uint64_t>> chunks;
    std::vector<std::string> names;         ///< "STEM_00000.vtu", in the index's directory
    std::vector<std::uint64_t> tetrahedra;  ///< each piece's, from the chunk table (for balancing shares)
    std::string index;                      ///< the .pvtu's text
};
PvtuPlan plan_pvtu(const ExportOptions& options);

/// Pieces written but not yet under their names, and their counts.
struct PvtuShare {
    std::vector<std::unique_ptr<AtomicOutputFile>> pieces;
    ExportReport report;
};

/// Writes pieces [first, end) of the plan, on every core, each numbering
/// its points itself.
PvtuShare write_pvtu_pieces(const ExportOptions& options, const PvtuPlan& plan, std::size_t first, std::size_t end);

/// The .pvtu index of the plan's pieces, written but not yet under its
/// name. Once every share is written: the pieces committed, then the index,
/// so that no reader ever sees an index whose pieces are missing.
std::unique_ptr<AtomicOutputFile> write_pvtu_index(const ExportOptions& options, const PvtuPlan& plan);

// --- verify ----------------------------------------------------------------

struct VerifyOptions {
    std::string input;               ///< leaves (.tets)
    std::string reference;           ///< optional: the mesh they were refined from (--input)
    double volume_tolerance = 1e-9;  ///< relative, for the whole and for each input tetrahedron
    /// With a reference: the input chunks [first, end) the leaves must cover,
    /// every tetrahedron of them by leaves of exactly its volume (end is
    /// clipped to the input's chunk count: the whole file by default).
    std::uint64_t first_chunk = 0;
    std::uint64_t end_chunk = ~std::uint64_t(0);
    std::size_t max_reported = 10;
    ProgressCallback progress;             ///< empty: silent (progress.h)
    unsigned threads = 0;                  ///< 0: every core (chunk_pipeline.h)
};

struct VerifyReport {
    bool ok = true;
    std::vector<std::string> errors;  ///< the first max_reported problems, each naming its faces
    std::uint64_t errors_total = 0;
    std::uint64_t leaves = 0;
    std::uint64_t interior_faces = 0;
    std::uint64_t boundary_faces = 0;
    std::uint64_t inverted = 0;  ///< inverted or degenerate leaves (is_sound_tetrahedron)
    double worst_radius_ratio = 0.0;
    double radius_ratio_p1 = 0.0;  ///< 1 % of the leaves are below this (within 1 %)
    double volume = 0.0;
    double boundary_area = 0.0;
    double reference_volume = 0.0;  ///< over the referenced input chunks, with --input
    double reference_boundary_area = 0.0;
    bool checked_against_reference = false;
    std::uint64_t covered_first = 0, covered_end = 0;  ///< input chunks checked for coverage
    std::uint64_t covered_tets = 0;                    ///< input tetrahedra found covered
    std::uint64_t peak_open_faces = 0;  ///< most faces waiting for their twin at once
    unsigned threads = 0;               ///< the pipeline ran on
};

/// Out-of-core conformity check: every face shared by exactly two leaves on
/// opposite sides; every other face on a face of its origin tetrahedron that
/// is a boundary face of the input (with a reference) and covered with the
/// right area; no leaf inverted or degenerate; volume conserved. Faces wait
/// for their twin in a map that holds only faces on the boundary of the
/// chunks read so far.
VerifyReport verify_mesh(const VerifyOptions& options);

// --- merge -----------------------------------------------------------------

struct MergeOptions {
    std::string input;   ///< a dataset directory (or a .tets file)
    std::string output;  ///< .tets
    std::string generator;
    ProgressCallback progress;  ///< empty: silent (progress.h)
};

/// One file of a complete dataset's parts, in canonical order: each chunk
/// read and its checksum checked, then copied as it is encoded (no
/// re-encoding), so the file has the dataset's pieces, leaf count and
/// content digest. The output appears when complete (atomic_file.h).
TetsSummary merge_dataset(const MergeOptions& options);

// --- info ------------------------------------------------------------------

/// Human-readable description (counts, box, chunk table summary, attributes,
/// completeness). Throws FormatError for an incomplete or damaged file. The
/// header, index and trailer are always checked; the chunks only with
/// `check_chunks` (every chunk read, checksums compared), and the text says
/// which was done.
std::string describe(const std::string& path, bool check_chunks = false);

}  // namespace tetstream
