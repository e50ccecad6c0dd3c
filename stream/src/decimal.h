// tetstream — a count a user wrote: decimal digits only, nothing else
// (std::stoull alone takes a sign, spaces and a trailing rest), at most 19
// of them, so it fits 64 bits.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace tetstream::detail {

inline std::optional<std::uint64_t> parse_decimal(const std::string& text) {
    if (text.empty() || text.size() > 19 || text.find_first_not_of("0123456789") != std::string::npos)
        return std::nullopt;
    return std::stoull(text);
}

}  // namespace tetstream::detail
