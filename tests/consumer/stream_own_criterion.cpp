// A user's program over the installed package: generates a box, refines it
// with a criterion of its own through the streaming entry point, verifies
// the leaves, and says what it found. Exit status 0 only if they conform.
#include <cmath>
#include <cstdio>
#include <string>

#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_stream.h"

namespace {

/// Splits edges that cross the cylinder x^2 + y^2 = 0.3^2 about the box's axis.
struct CrossesCylinder {
    static bool inside(const tetstream::Vertex& v) {
        const double x = v.position[0] - 0.5, y = v.position[1] - 0.5;
        return x * x + y * y < 0.09;
    }
    bool operator()(const tetstream::Vertex& a, const tetstream::Vertex& b) const { return inside(a) != inside(b); }
};

}  // namespace

int main(int argc, char** argv) {
    const std::string dir = argc > 1 ? argv[1] : ".";
    try {
        tetstream::GenBoxOptions box;
        box.cells = {4, 4, 4};
        box.output = dir + "/box.tets";
        tetstream::gen_box(box);

        tetstream::TetsReader input(box.output);
        tetstream::TetsHeader header;
        header.kind = tetstream::TetsKind::leaves;
        header.generator = "tetstream consumer";
        tetstream::TetsWriter output(dir + "/leaves.tets", header);
        tetstream::StreamSettings settings;
        settings.limits.max_level = 4;
        const tetstream::StreamResult r = tetstream::refine_stream(input, CrossesCylinder{}, output, settings);
        const tetstream::TetsSummary s = output.finish(input.chunk_count());

        tetstream::VerifyOptions verify;
        verify.input = dir + "/leaves.tets";
        verify.reference = box.output;
        const tetstream::VerifyReport v = tetstream::verify_mesh(verify);
        std::printf("consumer: %llu leaves from %llu tetrahedra on %u threads, digest %016llx, %s\n",
                    static_cast<unsigned long long>(s.tet_count), static_cast<unsigned long long>(r.input_tets),
                    r.threads, static_cast<unsigned long long>(s.digest), v.ok ? "verified" : "NOT conforming");
        return v.ok && s.tet_count > r.input_tets ? 0 : 1;
    } catch (const tetstream::Error& e) {
        std::fprintf(stderr, "consumer: %s\n", e.what());
        return 1;
    }
}
