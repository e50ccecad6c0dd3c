// tetstream — the OpenVDB grids a refinement samples.
//
// Loads scalar (float, double) and vector (Vec3s, Vec3d) grids from .vdb
// files, checks that each fits the criteria that read it, and keeps them as
// double-precision grids (exact for float input) so that one sampler type
// serves all. Everything is checked before any work starts: a missing file,
// a missing grid name (the message lists the grids that are there), a value
// type or grid class that does not fit is a GridError; so is a file whose
// structure fails vdb_file_check.h (checked before OpenVDB reads a byte of
// it) and a grid holding a NaN or an infinity anywhere. Grids are read in
// full at load (no delayed loading inside worker threads).
//
// Thread safety: loading and preparation are single-threaded; afterwards the
// grids are read-only and shared by all threads, each of which samples them
// through its own accessors (field_criterion.h).
#pragma once

#include <openvdb/openvdb.h>

#include <stdexcept>

#include "tetstream/core/error.h"
#include <string>
#include <vector>

namespace tetstream {

class GridError : public Error {
public:
    using Error::Error;
};

enum class FieldKind { scalar, vector };

struct Field {
    std::string file;
    std::string name;
    FieldKind kind = FieldKind::scalar;
    bool level_set = false;               ///< grid class level set (a signed distance)
    openvdb::DoubleGrid::Ptr scalar;      ///< kind == scalar
    openvdb::Vec3DGrid::Ptr vector;       ///< kind == vector
    double min_value = 0, max_value = 0;  ///< range of the active values (scalar)
    double voxel = 0;                     ///< voxel size (uniform scale)
    std::string label() const { return file + ":" + name; }
};

class GridSet {
public:
    /// Loads "FILE.vdb" (all its scalar and vector grids) or "FILE.vdb:NAME".
    void load(const std::string& spec);

    /// The file of a "FILE.vdb[:NAME]" spec (a colon before ".vdb" belongs
    /// to the path), as load() reads it.
    static std::string file_of(const std::string& spec);

    /// Adds a grid made in memory (for the built-in level set and tests).
    void add(Field field);

    /// The grid called `name` of the given kind, or the first grid of that
    /// kind if `name` is empty. `use` names the criterion, for messages.
    std::size_t find(const std::string& name, FieldKind kind, const std::string& use) const;

    std::vector<Field>& fields() { return fields_; }
    const std::vector<Field>& fields() const { return fields_; }

    /// Widens the narrow band of level set `index` so that it holds true
    /// distances at least out to `distance` (world units) from its zero
    /// crossing, by extending the signed distance (tools::dilateSdf).
    /// Returns true if it had to. Jobs no longer need it (band_exterior.h
    /// reads distances beyond the band); benchmarks that compare with peers
    /// on one grid do.
    bool widen_band(std::size_t index, double distance);


private:
    std::vector<Field> fields_;
};

/// A level set sphere made with OpenVDB's tools (float, converted).
Field make_sphere_level_set(const openvdb::Vec3d& center, double radius, double voxel, double half_width_voxels,
                            const std::string& name);

}  // namespace tetstream
