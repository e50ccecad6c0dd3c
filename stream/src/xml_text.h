// tetstream — text written into XML (the .vtu, .pvtu and .vtp writers).
#pragma once

#include <string>

namespace tetstream::detail {

/// Text as an XML attribute value: a name from a user's file (a grid's,
/// an output's) may hold any byte. Markup is escaped; control and
/// non-ASCII bytes, which XML 1.0 or its UTF-8 may not take, become '_'.
inline std::string xml_attribute(const std::string& text) {
    std::string out;
    for (const char ch : text) {
        const auto u = static_cast<unsigned char>(ch);
        if (ch == '&')
            out += "&amp;";
        else if (ch == '<')
            out += "&lt;";
        else if (ch == '>')
            out += "&gt;";
        else if (ch == '"')
            out += "&quot;";
        else if (ch == '\'')
            out += "&apos;";
        else
            out += u >= 0x20 && u < 0x7F ? ch : '_';
    }
    return out;
}

}  // namespace tetstream::detail
