// tetstream — text from a user's file made safe to quote in a message.
//
// Error messages quote what they found (a keyword, a grid name, a type
// name) and files may be damaged or hostile: control and non-ASCII bytes
// are shown as \xHH, and at most 200 bytes are kept, so a message can
// neither drive the terminal nor run to megabytes.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace tetstream {

inline std::string printable(std::string_view text) {
    std::string out;
    for (const char ch : text) {
        const auto u = static_cast<unsigned char>(ch);
        if (out.size() > 200) {
            out += "...";
            break;
        }
        if (u >= 0x20 && u < 0x7F) {
            out += ch;
        } else {
            char hex[8];
            std::snprintf(hex, sizeof hex, "\\x%02X", u);
            out += hex;
        }
    }
    return out;
}

}  // namespace tetstream
