// tetstream — the breadth-first traversal's templates (breadth_first.h,
// which includes this file last; not to be included alone): the roots, the
// levels, the edge table's lookups and the walk that emits the leaves in
// the depth-first order.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <limits>

#include "tetstream/core/detail/edge_decider.h"
#include "tetstream/core/detail/refiner_state.h"
#include "tetstream/core/detail/split_dispatch.h"
#include "tetstream/core/detail/split_step.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/tet_templates.h"

namespace tetstream {

/// One split of the breadth-first traversal, called by dispatch_split with
/// an element's frame (the same choice of template as the depth-first
/// engine's): the template's new edges through the edge table, then the
/// children appended to the next level with their split masks.
template <class Criterion>
struct BreadthFirstSplit {
    BreadthFirstRefiner& r;
    Criterion& criterion;
    detail::EdgeDecider<Criterion>& decide;
    std::uint32_t element;

    template <int kNewEdges, int kChildren, class EdgeList>
    void apply(const detail::TetFrame& frame, int index, const EdgeList& new_edges) {
        const TetSplitTemplate& t = kTetTemplates[index];
        const int new_edge_count = kNewEdges ? kNewEdges : t.new_edge_count;
        const int child_count = kChildren ? kChildren : t.child_count;
        const std::uint32_t input = r.elements_[element].input;
        // Indexed like child_edge; kParentEdge's entry is never read (no
        // child's mask has a bit for an unsplit parent edge).
        std::array<std::uint32_t, 32> new_mid{};
        std::uint64_t child_masks = 0;
        const auto& mask_bits = detail::kTetChildMaskBits[index];
        // The table is far larger than the caches: its slots for all the
        // new edges are fetched at once, not one miss after another.
        for (int i = 0; i < new_edge_count; ++i)
            r.prefetch_slot(*frame.at[new_edges[i][0]], *frame.at[new_edges[i][1]]);
        for (int i = 0; i < new_edge_count; ++i)
            if (r.edge(*frame.at[new_edges[i][0]], *frame.at[new_edges[i][1]], input, false, criterion, decide,
                       new_mid[i]))
                child_masks |= mask_bits[i];
        const auto first = static_cast<std::uint32_t>(r.elements_.size());
        const std::array<std::uint32_t, 10> point = r.elements_[element].at;
        for (int c = 0; c < child_count; ++c) {
            BreadthFirstRefiner::Element child{};
            for (int k = 0; k < 4; ++k)
                child.at[k] = point[t.children[c][k]];
            for (int k = 0; k < 6; ++k)
                child.at[4 + k] = new_mid[t.child_edge[c][k]];
            child.input = input;
            child.mask = static_cast<std::uint8_t>(child_masks >> (8 * c));
            r.elements_.push_back(child);
        }
        BreadthFirstRefiner::Element& parent = r.elements_[element];
        parent.first_child = first;
        parent.children = static_cast<std::uint8_t>(child_count);
        ++r.counters_.splits;
    }

    template <int kNewEdges, int kChildren>
    void apply_template(const detail::TetFrame& frame, int index) {
        apply<kNewEdges, kChildren>(frame, index, kTetTemplates[index].new_edges);
    }
};

inline BreadthFirstRefiner::EdgeSlot& BreadthFirstRefiner::slot_of(std::uint64_t t0, std::uint64_t t1) {
    const std::uint64_t tag = t1 & ~std::uint64_t(1);
    for (std::uint64_t i = slot_hash(t0) & table_mask_;; i = (i + 1) & table_mask_) {
        EdgeSlot& s = table_[i];
        if (s.input == 0 || (s.t0 == t0 && (s.t1 & ~std::uint64_t(1)) == tag)) return s;
    }
}

template <class Criterion>
bool BreadthFirstRefiner::edge(const Vertex& a, const Vertex& b, std::uint32_t input, bool split_by_rules,
                               Criterion& criterion, detail::EdgeDecider<Criterion>& decide, std::uint32_t& midpoint) {
    const std::uint64_t t0 = a.key.lo ^ b.key.lo;
    const std::uint64_t t1 = (a.key.hi + b.key.hi) & ~std::uint64_t(1);
    EdgeSlot& s = slot_of(t0, t1);
    if (s.input == 0) {
        // A new edge: decided here once for the whole unit.
        bool split = split_by_rules;
        double kept = std::numeric_limits<double>::quiet_NaN();  // a split the rules forced keeps no value
        if (!split_by_rules) {
            static constexpr std::array<std::array<std::uint8_t, 2>, 1> kOneEdge{{{0, 1}}};
            const Vertex* const ends[2] = {&a, &b};
            split = decide(ends, kOneEdge, 1, false) & 1u;
            if constexpr (detail::EdgeDecider<Criterion>::kKeepsValues) kept = decide.kept[0];
        }
        s = {t0, t1 | std::uint64_t(split), 0, input + 1};
        note_slot_used(s);
        if (!split) return false;
        Vertex m;
        detail::emit_midpoint(a, b, m, criterion, kept);
        s.vertex = add_vertex(m);
        midpoint = s.vertex;
        return true;
    }
    if (!(s.t1 & 1u)) return false;
    if (s.input != input + 1) {
        // Made for another input of the unit: the same vertex but for the
        // faces of this input it lies on.
        Vertex m = vertices_[s.vertex];
        m.input_faces = a.input_faces & b.input_faces;
        s.vertex = add_vertex(m);
        s.input = input + 1;
    }
    midpoint = s.vertex;
    return true;
}

template <class Criterion, class Corners>
void BreadthFirstRefiner::make_roots(const Vertex* vertices, std::size_t first, std::size_t count, Corners& corners,
                                     Criterion& criterion, detail::EdgeDecider<Criterion>& decide) {
    for (std::size_t i = 0; i < count; ++i) {
        const std::array<std::uint32_t, 4>& c = corners(first + i);
        make_room_in_table(6);  // a group's roots fit the budget (refine)
        Element root{};
        for (int k = 0; k < 4; ++k) {
            Vertex v = vertices[c[k]];
            v.input_faces = input_corner_faces(k);
            root.at[k] = add_vertex(v);
        }
        const Vertex* at[4] = {&vertices_[root.at[0]], &vertices_[root.at[1]], &vertices_[root.at[2]],
                               &vertices_[root.at[3]]};
        const auto input = static_cast<std::uint32_t>(i);
        // Edges a settling criterion rules out whole get the rules alone;
        // those the rules split still enter the table, those they do not
        // stay out of it (another input may ask the criterion, with the
        // same answer).
        std::uint32_t by_rules = 0;
        bool settled = false;
        if constexpr (TetrahedronSettlingCriterion<Criterion>) {
            settled = criterion.splits_no_edge(*at[0], *at[1], *at[2], *at[3]);
            if (settled) by_rules = decide.by_rules_alone(at, kTetEdgeCorners, 6, false);
        }
        counters_.settled += settled;
        for (int e = 0; e < 6; ++e) {
            const Vertex& a = *at[kTetEdgeCorners[e][0]];
            const Vertex& b = *at[kTetEdgeCorners[e][1]];
            if (settled && !(by_rules >> e & 1u)) continue;
            if (edge(a, b, input, settled, criterion, decide, root.at[4 + e]))
                root.mask = static_cast<std::uint8_t>(root.mask | 1u << e);
        }
        root.input = input;
        elements_.push_back(root);
    }
    counters_.inputs += count;
}

template <class Criterion>
void BreadthFirstRefiner::split_levels(Criterion& criterion, detail::EdgeDecider<Criterion>& decide) {
    std::size_t begin = 0;
    std::uint32_t level = 0;
    while (begin < elements_.size()) {
        const std::size_t end = elements_.size();
        for (std::size_t e = begin; e < end; ++e) {
            if (elements_[e].mask == 0) continue;
            if (!make_room_for_split()) return;  // the rest goes depth-first
            const Element& x = elements_[e];
            detail::TetFrame frame{};
            for (int k = 0; k < 10; ++k)
                frame.at[k] = vertices_.data() + x.at[k];
            frame.mask = x.mask;
            BreadthFirstSplit<Criterion> split{*this, criterion, decide, static_cast<std::uint32_t>(e)};
            detail::dispatch_split(frame, limits_.octahedron_diagonal, split);
        }
        if (end != elements_.size()) ++level;
        begin = end;
    }
    counters_.max_depth = std::max(counters_.max_depth, level);
}

template <class Criterion, class Sink, class InputStart>
void BreadthFirstRefiner::emit_leaves(std::size_t first, std::size_t count, Criterion& criterion, Sink& sink,
                                      InputStart& input_start) {
    const Vertex* const v = vertices_.data();
    const auto leaf = [&](const Element& x) {
        sink(v[x.at[0]], v[x.at[1]], v[x.at[2]], v[x.at[3]]);
        ++counters_.leaves;
    };
    for (std::size_t i = 0; i < count; ++i) {
        input_start(first + i);
        walk_.assign(1, static_cast<std::uint32_t>(i));
        // The depth-first engine's stack, replayed: a split emits its leaf
        // children (last first) and pushes the others (last first, so the
        // first is refined next).
        while (!walk_.empty()) {
            const Element& x = elements_[walk_.back()];
            walk_.pop_back();
            if (x.mask == 0) {
                leaf(x);
            } else if (x.children == 0) {
                depth_first_.refine_element({&v[x.at[0]], &v[x.at[1]], &v[x.at[2]], &v[x.at[3]]}, criterion, sink);
                ++counters_.depth_first_elements;
            } else {
                for (int c = x.children - 1; c >= 0; --c)
                    if (elements_[x.first_child + c].mask == 0) leaf(elements_[x.first_child + c]);
                for (int c = x.children - 1; c >= 0; --c)
                    if (elements_[x.first_child + c].mask != 0) walk_.push_back(x.first_child + c);
            }
        }
    }
}

template <EdgeCriterion Criterion, TetLeafSink Sink, class Corners, class InputStart>
void BreadthFirstRefiner::refine(const Vertex* vertices, std::size_t count, Corners&& corners, Criterion& criterion,
                                 Sink& sink, InputStart&& input_start, CornersSampled) {
    for (std::size_t i = 0; i < count; ++i) {
        const std::array<std::uint32_t, 4>& c = corners(i);
        if (!(orient3d(vertices[c[0]].position, vertices[c[1]].position, vertices[c[2]].position,
                       vertices[c[3]].position) > 0.0))
            throw BatchInputError(i, detail::kNotPositiveTetrahedron);
    }
    // Inputs in groups whose roots fill at most a sixteenth of the budget
    // (a root holds up to ten vertices and six table slots).
    const std::size_t group = std::max<std::size_t>(1, settings_.max_elements / 16 / 10);
    for (std::size_t first = 0; first < count; first += group) {
        const std::size_t n = std::min(group, count - first);
        detail::EdgeDecider<Criterion> decide(criterion, limits_, no_cache_);
        start_unit();
        make_roots(vertices, first, n, corners, criterion, decide);
        split_levels(criterion, decide);
        counters_.decisions += decide.decisions;
        counters_.evaluations += decide.evaluations;
        note_unit(n);
        emit_leaves(first, n, criterion, sink, input_start);
    }
}

}  // namespace tetstream
