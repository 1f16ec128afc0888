#pragma once
// The data of a Blender script toonkit wrote: TOONKIT_DATA_BASE64 = "<base64 of the JSON>".
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

inline std::string base64Decode(const std::string& text) {
    const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    uint32_t bits = 0;
    int n = 0;
    for (char c : text) {
        if (c == '=') break;
        bits = bits << 6 | static_cast<uint32_t>(alphabet.find(c));
        if ((n += 6) >= 8) out += static_cast<char>((bits >> (n -= 8)) & 0xFF);
    }
    return out;
}

inline nlohmann::json blenderScriptData(const std::string& text) {
    const std::string open = "TOONKIT_DATA_BASE64 = \"";
    size_t a = text.find(open), b = text.find("\"\n", a + open.size());
    EXPECT_NE(a, std::string::npos);
    if (a == std::string::npos) return nullptr;
    return nlohmann::json::parse(base64Decode(text.substr(a + open.size(), b - a - open.size())));
}
