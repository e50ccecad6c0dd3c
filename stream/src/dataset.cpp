// tetstream — datasets of parts; see dataset.h and docs/format.md.
#include "tetstream/stream/dataset.h"
#include "tetstream/stream/work_blocks.h"

#include <nlohmann/json.hpp>
#include <xxhash.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tetstream/stream/atomic_file.h"

namespace tetstream {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::uint64_t parse_hex_digest(const json& j) {
    const std::string s = j.get<std::string>();
    if (s.size() != 16 || s.find_first_not_of("0123456789abcdef") != std::string::npos)
        throw std::invalid_argument("'" + s + "' is not 16 hexadecimal digits");
    return std::stoull(s, nullptr, 16);
}

/// The manifest's content, without its id: what the id is the hash of.
json content_of(const DatasetManifest& m) {
    json units = json::array();
    for (const DatasetUnit& u : m.units)
        units.push_back({u.first_block, u.end_block, u.cost});
    return {{"format", "tetstream dataset"},
            {"version", 1},
            {"input",
             {{"path", m.input},
              {"digest", hex_digest(m.input_digest)},
              {"tets", m.input_tets},
              {"chunks", m.input_chunks},
              {"blocks", m.input_blocks}}},
            {"job", m.job_key},
            {"chunk_first_block", m.chunk_first_block},
            {"units", units}};
}

std::uint64_t id_of(const json& content) {
    const std::string text = content.dump();
    return XXH3_64bits(text.data(), text.size());
}

/// The units must tile the blocks [0, input_blocks) in order, and the
/// chunks' first blocks rise from 0 to input_blocks.
std::string manifest_fault(const DatasetManifest& m) {
    if (m.chunk_first_block.size() != m.input_chunks + 1 || m.chunk_first_block.front() != 0 ||
        m.chunk_first_block.back() != m.input_blocks || !std::is_sorted(m.chunk_first_block.begin(), m.chunk_first_block.end()))
        return "the chunks' first blocks do not number the input's " + std::to_string(m.input_blocks) + " blocks";
    if (m.units.empty() && m.input_blocks != 0) return "no units";
    if (m.units.size() > kMaxDatasetUnits) return std::to_string(m.units.size()) + " units, more than the format allows";
    std::uint64_t next = 0;
    for (std::size_t u = 0; u < m.units.size(); ++u) {
        if (m.units[u].first_block != next || m.units[u].end_block <= next)
            return "unit " + std::to_string(u) + " does not start where unit " + std::to_string(u) + " - 1 ends";
        next = m.units[u].end_block;
    }
    if (next != m.input_blocks) return "the units end at block " + std::to_string(next) + " of " + std::to_string(m.input_blocks);
    return {};
}

}  // namespace

DatasetManifest make_manifest(const TetsReader& input, std::string job_key, std::vector<DatasetUnit> units) {
    DatasetManifest m;
    m.input = input.path();
    m.input_digest = input.summary().digest;
    m.input_tets = input.summary().tet_count;
    m.input_chunks = input.chunk_count();
    const WorkBlocks blocks(input.index());
    m.input_blocks = blocks.count();
    for (std::uint64_t c = 0; c <= blocks.chunk_count(); ++c)
        m.chunk_first_block.push_back(blocks.first_of_chunk(c));
    m.job_key = std::move(job_key);
    m.units = std::move(units);
    if (const std::string fault = manifest_fault(m); !fault.empty())
        throw SettingError(input.path() + ": a dataset's units must tile its blocks: " + fault);
    m.id = id_of(content_of(m));
    return m;
}

std::string manifest_path(const std::string& dir) {
    return (fs::path(dir) / kManifestName).string();
}

std::string part_path(const std::string& dir, std::uint64_t unit) {
    char name[32];
    std::snprintf(name, sizeof name, "unit-%06llu.tets", static_cast<unsigned long long>(unit));
    return (fs::path(dir) / name).string();
}

std::string shard_record_path(const std::string& dir, std::uint64_t shard, std::uint64_t shards) {
    char name[48];
    std::snprintf(name, sizeof name, "shard-%04llu-of-%04llu.json", static_cast<unsigned long long>(shard),
                  static_cast<unsigned long long>(shards));
    return (fs::path(dir) / name).string();
}

bool names_dataset(const std::string& path) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) return true;
    if (path.empty()) return false;
    if (path.back() == '/') return true;
    return fs::path(path).filename().string().find('.') == std::string::npos;
}

void write_manifest(const std::string& dir, const DatasetManifest& m) {
    json j = content_of(m);
    j["id"] = hex_digest(m.id);
    const std::string text = j.dump(1) + "\n";
    AtomicOutputFile out(manifest_path(dir));
    out.write(text.data(), text.size());
    out.commit();
}

DatasetManifest read_manifest(const std::string& dir) {
    const std::string path = manifest_path(dir);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(dir + ": not a dataset: no " + kManifestName + " in it");
    std::stringstream text;
    text << in.rdbuf();
    DatasetManifest m;
    try {
        const json j = json::parse(text.str());
        if (j.at("format") != "tetstream dataset") throw std::invalid_argument("not a tetstream dataset manifest");
        if (j.at("version") != 1) throw std::invalid_argument("dataset version " + j.at("version").dump() + " is not supported");
        const json& input = j.at("input");
        m.input = input.at("path").get<std::string>();
        m.input_digest = parse_hex_digest(input.at("digest"));
        m.input_tets = input.at("tets").get<std::uint64_t>();
        m.input_chunks = input.at("chunks").get<std::uint64_t>();
        m.input_blocks = input.at("blocks").get<std::uint64_t>();
        m.job_key = j.at("job").get<std::string>();
        m.chunk_first_block = j.at("chunk_first_block").get<std::vector<std::uint64_t>>();
        for (const json& u : j.at("units")) {
            if (!u.is_array() || u.size() != 3) throw std::invalid_argument("a unit is not [first, end, cost]");
            m.units.push_back({u[0].get<std::uint64_t>(), u[1].get<std::uint64_t>(), u[2].get<std::uint64_t>()});
        }
        m.id = parse_hex_digest(j.at("id"));
    } catch (const std::exception& e) {
        throw FormatError(path + ": malformed manifest: " + e.what());
    }
    if (id_of(content_of(m)) != m.id)
        throw FormatError(path + ": the manifest does not match its id: it is damaged or was edited");
    if (const std::string fault = manifest_fault(m); !fault.empty()) throw FormatError(path + ": " + fault);
    return m;
}

std::vector<DatasetUnit> plan_units(const std::vector<std::uint64_t>& block_costs, std::uint64_t units) {
    std::vector<DatasetUnit> plan;
    if (block_costs.empty()) return plan;
    units = std::clamp<std::uint64_t>(units, 1, kMaxDatasetUnits);
    long double total = 0;
    for (const std::uint64_t c : block_costs)
        total += static_cast<long double>(c);
    // Unit k ends at the first block where the running cost reaches
    // (k + 1) / units of the total.
    DatasetUnit current;
    long double running = 0;
    for (std::uint64_t b = 0; b < block_costs.size(); ++b) {
        running += static_cast<long double>(block_costs[b]);
        current.cost += block_costs[b];
        current.end_block = b + 1;
        const long double share = total * static_cast<long double>(plan.size() + 1) / static_cast<long double>(units);
        if (running >= share || b + 1 == block_costs.size()) {
            plan.push_back(current);
            current = DatasetUnit{b + 1, b + 1, 0};
        }
    }
    return plan;
}

UnitRange shard_units(const std::vector<DatasetUnit>& units, std::uint64_t shard, std::uint64_t shards) {
    if (shards == 0 || shard >= shards)
        throw SettingError("shard " + std::to_string(shard) + " of " + std::to_string(shards) +
                           ": expected 0 <= I < N");
    std::vector<std::uint64_t> costs;
    costs.reserve(units.size());
    for (const DatasetUnit& u : units)
        costs.push_back(u.cost);
    const auto [first, end] = contiguous_share(costs, shard, shards);
    return {first, end};
}

std::string part_generator(const DatasetManifest& m, std::uint64_t unit, const std::string& generator) {
    std::string text = "tetstream dataset " + hex_digest(m.id) + " unit " + std::to_string(unit);
    if (!generator.empty()) text += " | " + generator;
    return text.substr(0, 191);
}

std::string part_fault(const DatasetManifest& m, std::uint64_t unit, const TetsReader& part) {
    if (part.header().kind != TetsKind::leaves) return "not a file of leaves";
    const std::string expected = "tetstream dataset " + hex_digest(m.id) + " unit " + std::to_string(unit);
    const std::string& g = part.header().generator;
    if (g.compare(0, expected.size(), expected) != 0 || (g.size() > expected.size() && g[expected.size()] != ' '))
        return "not unit " + std::to_string(unit) + " of this dataset (" + hex_digest(m.id) + "): its header says '" +
               g.substr(0, 60) + "'";
    if (part.summary().source_chunk_count != m.input_chunks)
        return "refined from a file of " + std::to_string(part.summary().source_chunk_count) + " chunks, the input has " +
               std::to_string(m.input_chunks);
    const DatasetUnit& u = m.units[unit];
    for (const ChunkEntry& e : part.index()) {
        const std::uint64_t block =
            e.source_chunk < m.input_chunks ? m.chunk_first_block[e.source_chunk] + (e.sequence >> 32) : ~0ull;
        if (block < u.first_block || block >= u.end_block)
            return "a piece (source chunk " + std::to_string(e.source_chunk) + ", sequence " + std::to_string(e.sequence) +
                   ") lies outside the unit's blocks " + std::to_string(u.first_block) + ":" + std::to_string(u.end_block);
    }
    return {};
}

DatasetStatus dataset_status(const std::string& dir) {
    DatasetStatus s;
    s.manifest = read_manifest(dir);
    for (std::uint64_t u = 0; u < s.manifest.units.size(); ++u) {
        const std::string path = part_path(dir, u);
        std::error_code ec;
        if (!fs::exists(path, ec)) {
            s.missing.push_back(u);
            continue;
        }
        try {
            TetsReader part(path);
            if (std::string fault = part_fault(s.manifest, u, part); !fault.empty()) {
                s.faulty.emplace_back(u, path + ": " + fault);
                continue;
            }
            ++s.present;
            s.leaves += part.summary().tet_count;
            s.bytes += fs::file_size(path, ec);
        } catch (const Error& e) {
            s.faulty.emplace_back(u, e.what());
        }
    }
    return s;
}

std::string unit_list(const std::vector<std::uint64_t>& units, std::size_t most) {
    std::string text;
    std::size_t items = 0;
    for (std::size_t i = 0; i < units.size();) {
        std::size_t j = i;
        while (j + 1 < units.size() && units[j + 1] == units[j] + 1)
            ++j;
        if (items == most) return text + ", ...";
        if (!text.empty()) text += ", ";
        text += std::to_string(units[i]);
        if (j > i) {
            text += '-';
            text += std::to_string(units[j]);
        }
        ++items;
        i = j + 1;
    }
    return text;
}

}  // namespace tetstream
