// tetstream selftest: checks the compiled subdivision templates.
#pragma once

namespace tetstream::cli {

/// Regenerates the templates and compares them with the compiled table,
/// checks every template on the reference tetrahedron, counts the
/// configurations; prints a report and returns the exit code.
int run_selftest();

}  // namespace tetstream::cli
