// tetstream-generate-templates: writes core/include/tetstream/core/tet_templates.inc.
//   tetstream-generate-templates OUTPUT_FILE
#include <cstdio>
#include <fstream>
#include <iostream>

#include "tetstream/core/tet_template_generator.h"

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: tetstream-generate-templates OUTPUT_FILE\n";
        return 2;
    }
    const std::string text = tetstream::format_tet_templates(tetstream::generate_tet_templates());
    const std::string tmp = std::string(argv[1]) + ".tmp";
    {
        std::ofstream out(tmp, std::ios::binary);
        out << text;
        if (!out.flush()) {
            std::cerr << "tetstream-generate-templates: cannot write " << tmp << "\n";
            return 1;
        }
    }
    if (std::rename(tmp.c_str(), argv[1]) != 0) {
        std::cerr << "tetstream-generate-templates: cannot rename " << tmp << " to " << argv[1] << "\n";
        return 1;
    }
    return 0;
}
