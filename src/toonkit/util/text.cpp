#include "toonkit/util/text.h"

#include <nlohmann/json.hpp>

namespace toonkit {

std::string commentText(std::string_view s) {
    return nlohmann::json(std::string(s))
        .dump(-1, ' ', true, nlohmann::json::error_handler_t::replace);
}

std::string validUtf8(std::string_view s) {
    // Dumping with `replace` and parsing back is nlohmann's own UTF-8 validation, so the two
    // agree on what is valid.
    std::string quoted = nlohmann::json(std::string(s))
                             .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return nlohmann::json::parse(quoted).get<std::string>();
}

namespace {
// The five characters markup gives meaning to; XML also encodes whitespace in attributes and
// drops the control characters XML 1.0 cannot hold at all.
std::string markupText(std::string_view in, bool xml) {
    std::string o;
    for (char ch : validUtf8(in)) {
        const auto c = static_cast<unsigned char>(ch);
        switch (c) {
            case '&':
                o += "&amp;";
                continue;
            case '<':
                o += "&lt;";
                continue;
            case '>':
                o += "&gt;";
                continue;
            case '"':
                o += "&quot;";
                continue;
            case '\'':
                o += xml ? "&apos;" : "&#39;";
                continue;
        }
        if (!xml)
            o += ch;
        else if (c == '\t' || c == '\n' || c == '\r')
            o += "&#" + std::to_string(c) + ";";
        else
            o += c < 0x20 || c == 0x7f ? '?' : ch;
    }
    return o;
}
}  // namespace

std::string htmlText(std::string_view in) { return markupText(in, false); }
std::string xmlText(std::string_view in) { return markupText(in, true); }

std::string truncateUtf8(std::string_view s, size_t maxBytes) {
    if (s.size() <= maxBytes) return std::string(s);
    size_t end = maxBytes;
    // Back up over continuation bytes (10xxxxxx) to the start of the cut sequence.
    while (end > 0 && (static_cast<unsigned char>(s[end]) & 0xC0) == 0x80) --end;
    return std::string(s.substr(0, end));
}

std::string base64Encode(std::string_view bytes) {
    static constexpr char kAlphabet[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    size_t i = 0;
    for (; i + 3 <= bytes.size(); i += 3) {
        uint32_t v = static_cast<uint8_t>(bytes[i]) << 16 |
                     static_cast<uint8_t>(bytes[i + 1]) << 8 | static_cast<uint8_t>(bytes[i + 2]);
        out += kAlphabet[v >> 18];
        out += kAlphabet[(v >> 12) & 63];
        out += kAlphabet[(v >> 6) & 63];
        out += kAlphabet[v & 63];
    }
    if (size_t rest = bytes.size() - i) {
        uint32_t v = static_cast<uint8_t>(bytes[i]) << 16;
        if (rest == 2) v |= static_cast<uint8_t>(bytes[i + 1]) << 8;
        out += kAlphabet[v >> 18];
        out += kAlphabet[(v >> 12) & 63];
        out += rest == 2 ? kAlphabet[(v >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

std::string fileNameStem(std::string_view name, size_t maxBytes) {
    std::string s;
    for (char c : name) {
        if (s.size() >= maxBytes) break;
        s += (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ? c : '_';
    }
    if (s.empty()) s = "_";
    return s;
}

uint64_t fnv1a64(std::string_view s) {
    uint64_t h = 14695981039346656037ull;
    for (char c : s) {
        h ^= static_cast<uint8_t>(c);
        h *= 1099511628211ull;
    }
    return h;
}

std::string shortHash(std::string_view s) {
    static constexpr char kHex[] = "0123456789abcdef";
    uint64_t h = fnv1a64(s);
    std::string out(8, '0');
    for (int i = 0; i < 8; ++i) out[i] = kHex[(h >> (60 - 4 * i)) & 15];
    return out;
}

bool couldBeFilePath(std::string_view s) {
    if (s.empty() || s.size() > 4095 || s.find('\0') != std::string_view::npos) return false;
    size_t start = 0;
    while (start <= s.size()) {
        size_t end = s.find('/', start);
        if (end == std::string_view::npos) end = s.size();
        if (end - start > 255) return false;
        start = end + 1;
    }
    return true;
}

}  // namespace toonkit
