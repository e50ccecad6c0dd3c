// tetstream verify: a .tets file is a conforming mesh (out of core).
#include <memory>

#include "cli.h"
#include "report_json.h"
#include "verify_options.h"

namespace tetstream::cli {

Subcommand add_verify(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand("verify", "Check, out of core, that a .tets file is a conforming mesh");
    auto o = std::make_shared<VerifyCommand>();
    add_verify_options(cmd, *o);
    context.add_common(cmd);
    return {cmd, [o, &context] {
                finish_verify_options(*o, context);
                const VerifyReport r = verify_mesh(o->options);
                print_verify_report(o->options, r);
                write_report(context.report_path, verify_report_json(o->options, r), "verify");
                return r.ok ? 0 : 1;
            }};
}

}  // namespace tetstream::cli
