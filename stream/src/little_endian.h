// tetstream — little-endian fields in byte buffers, for the .tets codec
// (tets_file.cpp, chunk_payload.cpp; the host is little-endian, checked
// there at compile time).
#pragma once

#include <cstring>

namespace tetstream::detail {

template <class T>
void put(unsigned char* p, T v) {
    std::memcpy(p, &v, sizeof v);
}

template <class T>
T get(const unsigned char* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return v;
}

}  // namespace tetstream::detail
