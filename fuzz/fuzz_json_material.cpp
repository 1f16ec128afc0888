// libFuzzer target: the toonkit JSON material reader, and its writer on what it accepts.
#include <cstdint>
#include <sstream>
#include <string>

#include "toonkit/material/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    toonkit::Diagnostics diag;
    try {
        auto mats = toonkit::parseJsonMaterials(
            std::string(reinterpret_cast<const char*>(data), size), "fuzz.json", diag);
        for (const auto& m : mats) {
            std::ostringstream out;
            toonkit::writeJsonMaterial(out, m);
            toonkit::Diagnostics d2;
            auto back = toonkit::parseJsonMaterials(out.str(), "roundtrip.json", d2);
            if (back.size() != 1 || !(back[0] == m))
                __builtin_trap();  // written materials read back exactly
        }
    } catch (const toonkit::Error&) {
    }
    return 0;
}
