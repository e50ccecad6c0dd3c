// tetstream — loading and preparing OpenVDB grids; see grid_set.h.
#include "tetstream/criteria/grid_set.h"

#include "grid_conversion.h"

#include "tetstream/criteria/bricked_grid.h"
#include "tetstream/criteria/vdb_file_check.h"
#include "tetstream/core/printable.h"

#include <openvdb/tools/Count.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>

namespace tetstream {

using detail::converted;
using detail::finish_scalar;
using detail::to_double;

namespace {

void initialize_openvdb() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

/// The same for vector grids: OpenVDB's converting tree constructor
/// refuses vector value types, so copy the topology and cast every value
/// (voxels, tiles and the background).
template <class TargetGrid, class SourceGrid>
typename TargetGrid::Ptr converted_values(const SourceGrid& g) {
    using Value = typename TargetGrid::ValueType;
    auto tree =
        std::make_shared<typename TargetGrid::TreeType>(g.tree(), Value(g.background()), openvdb::TopologyCopy());
    auto source = g.getConstAccessor();
    for (auto it = tree->beginValueAll(); it; ++it)
        it.setValue(Value(source.getValue(it.getCoord())));
    typename TargetGrid::Ptr d = TargetGrid::create(tree);
    d->setTransform(g.transform().copy());
    d->setGridClass(g.getGridClass());
    d->setName(g.getName());
    return d;
}

bool finite(double v) {
    return std::isfinite(v);
}
bool finite(const openvdb::Vec3d& v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

/// A NaN or an infinity anywhere in a grid (a voxel, a tile or the
/// background, active or not: the samplers read them all) is an error.
/// Leaf nodes are checked through their buffers (a value iterator costs
/// several times as much a voxel), then the tiles; the voxel named is the
/// first bad one of a leaf node if there is one, else of a tile.
template <class GridT>
void check_finite(const GridT& g, const std::string& label) {
    auto fail = [&](const openvdb::Coord& c) {
        throw GridError(label + ": the value at voxel (" + std::to_string(c.x()) + ", " + std::to_string(c.y()) +
                        ", " + std::to_string(c.z()) + ") is not finite");
    };
    if (!finite(g.background())) throw GridError(label + ": the background value is not finite");
    for (auto leaf = g.tree().cbeginLeaf(); leaf; ++leaf) {
        const auto* v = leaf->buffer().data();
        bool all = true;
        for (openvdb::Index i = 0; i < leaf->size(); ++i)
            all &= finite(v[i]);
        if (all) continue;
        for (openvdb::Index i = 0; i < leaf->size(); ++i)
            if (!finite(v[i])) fail(leaf->offsetToGlobalCoord(i));
    }
    auto tile = g.tree().cbeginValueAll();
    tile.setMaxDepth(GridT::TreeType::ValueAllCIter::LEAF_DEPTH - 1);  // tiles only
    for (; tile; ++tile)
        if (!finite(*tile)) fail(tile.getCoord());
}

/// A field of a grid read from `path`; checks its values and voxels.
Field field_of(const openvdb::GridBase::Ptr& base, const std::string& path, const std::string& name) {
    Field f;
    f.file = path;
    f.name = name;
    if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) {
        f.scalar = to_double(*g);
    } else if (auto gd = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) {
        f.scalar = gd;
    } else if (auto v = openvdb::gridPtrCast<openvdb::Vec3SGrid>(base)) {
        f.kind = FieldKind::vector;
        f.vector = converted_values<openvdb::Vec3DGrid>(*v);
    } else if (auto vd = openvdb::gridPtrCast<openvdb::Vec3DGrid>(base)) {
        f.kind = FieldKind::vector;
        f.vector = vd;
    } else {
        throw GridError(f.label() + ": value type " + base->valueType() + " is not supported");
    }
    if (f.kind == FieldKind::scalar) {
        check_finite(*f.scalar, f.label());
        finish_scalar(f);
    } else {
        check_finite(*f.vector, f.label());
        f.voxel = f.vector->voxelSize()[0];
    }
    const openvdb::Vec3d vs = f.kind == FieldKind::scalar ? f.scalar->voxelSize() : f.vector->voxelSize();
    if (!(vs[0] > 0.0) || !std::isfinite(vs[0]))
        throw GridError(f.label() + ": the voxel size " + std::to_string(vs[0]) + " is not a positive number");
    if (!(std::fabs(vs[0] - vs[1]) <= 1e-12 * vs[0] && std::fabs(vs[0] - vs[2]) <= 1e-12 * vs[0]))
        throw GridError(f.label() + ": voxels are not cubes; resample the grid to a uniform scale");
    return f;
}

}  // namespace

namespace detail {

void finish_scalar(Field& f) {
    f.level_set = f.scalar->getGridClass() == openvdb::GRID_LEVEL_SET;
    const auto range = openvdb::tools::minMax(f.scalar->tree());
    f.min_value = range.min();
    f.max_value = range.max();
    f.voxel = f.scalar->voxelSize()[0];
}

}  // namespace detail

std::string GridSet::file_of(const std::string& spec) {
    const auto dot = spec.rfind(".vdb");
    return dot != std::string::npos && dot + 4 < spec.size() && spec[dot + 4] == ':' ? spec.substr(0, dot + 4) : spec;
}

void GridSet::load(const std::string& spec) {
    initialize_openvdb();
    // FILE.vdb:NAME; a colon inside a path before ".vdb" is part of the path.
    const std::string path = file_of(spec);
    const std::string name = path.size() < spec.size() ? spec.substr(path.size() + 1) : std::string();
    if (!std::filesystem::exists(path)) throw GridError(path + ": no such grid file");
    // Every length in the file checked before OpenVDB allocates by it.
    const std::vector<VdbGridEntry> entries = check_vdb_file(path);
    std::vector<const VdbGridEntry*> wanted;
    for (const VdbGridEntry& e : entries)
        if (name.empty() ? e.supported : e.name == name) wanted.push_back(&e);
    if (!name.empty() && wanted.empty()) {
        std::string list;
        for (const VdbGridEntry& e : entries)
            list += (list.empty() ? "" : ", ") + printable(e.name);
        throw GridError(path + ": no grid named '" + name + "'; the file has: " + (list.empty() ? "none" : list));
    }
    if (!name.empty() && !wanted.front()->supported)
        throw GridError(path + ":" + name + ": value type " + wanted.front()->value_type +
                        " is not supported (float, double, vec3s, vec3d)");
    if (wanted.empty()) throw GridError(path + ": no float, double or vec3 grid in the file");
    openvdb::io::File file(path);
    try {
        file.open(/*delayLoad=*/false);  // read the voxels now, not later inside a worker thread
        for (const VdbGridEntry* e : wanted)
            fields_.push_back(field_of(file.readGrid(e->name), path, e->name));
    } catch (const openvdb::Exception& e) {
        throw GridError(path + (wanted.size() == 1 ? ":" + printable(wanted.front()->name) : std::string()) +
                        ": OpenVDB cannot read it (damaged?): " + e.what());
    }
    file.close();
}

void GridSet::add(Field field) {
    fields_.push_back(std::move(field));
}

std::size_t GridSet::find(const std::string& name, FieldKind kind, const std::string& use) const {
    const char* kind_name = kind == FieldKind::scalar ? "scalar" : "vec3";
    for (std::size_t i = 0; i < fields_.size(); ++i)
        if ((name.empty() || fields_[i].name == name) && fields_[i].kind == kind) return i;
    std::string list;
    for (const Field& f : fields_)
        list += (list.empty() ? "" : ", ") + f.name + (f.kind == FieldKind::scalar ? " (scalar)" : " (vec3)");
    if (name.empty())
        throw GridError(use + " needs a " + kind_name +
                        " grid; loaded: " + (list.empty() ? "none" : list));
    throw GridError(use + " reads grid '" + name + "', which is not a loaded " + kind_name +
                    " grid; loaded: " + (list.empty() ? "none" : list));
}

Field make_sphere_level_set(const openvdb::Vec3d& center, double radius, double voxel, double half_width_voxels,
                            const std::string& name) {
    initialize_openvdb();
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(static_cast<float>(radius),
                                                                      openvdb::Vec3f(center), static_cast<float>(voxel),
                                                                      static_cast<float>(half_width_voxels));
    g->setName(name);
    Field f;
    f.file = "(built in)";
    f.name = name;
    f.scalar = to_double(*g);
    finish_scalar(f);
    return f;
}

}  // namespace tetstream
