// libFuzzer target: the Unity .mat reader. Any input must load or be refused with a
// toonkit::Error; nothing else may escape, crash or hang.
#include <cstdint>
#include <string>

#include "toonkit/material/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    toonkit::Diagnostics diag;
    try {
        toonkit::parseUnityMat(std::string(reinterpret_cast<const char*>(data), size), "fuzz.mat",
                               diag);
    } catch (const toonkit::Error&) {
    }
    return 0;
}
