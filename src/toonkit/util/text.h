#pragma once
// Strings from input (glTF names, .mat m_Name, file paths) on their way into the files toonkit
// writes. Each function makes one kind of place safe by construction, whatever the string holds.

#include <cstdint>
#include <string>
#include <string_view>

namespace toonkit {

// `s` as a double-quoted JSON string with every byte outside printable ASCII escaped
// (\n, \u2028, \u00e9, ...) and invalid UTF-8 replaced by U+FFFD: one line of printable ASCII
// that no comment syntax (Python '#', POV-Ray '//', HTML) can be broken out of.
std::string commentText(std::string_view s);

// `s` as HTML text or a double- or single-quoted attribute value: valid UTF-8, with & < > " '
// as character references.
std::string htmlText(std::string_view s);
// The same for XML (JUnit reports): &apos;, tab and line breaks as references (attribute
// values keep them), and the control characters XML 1.0 cannot hold replaced by '?'.
std::string xmlText(std::string_view s);

// `s` as valid UTF-8: invalid sequences replaced by U+FFFD.
std::string validUtf8(std::string_view s);

// The longest prefix of `s` of at most `maxBytes` bytes that does not cut a UTF-8 sequence.
std::string truncateUtf8(std::string_view s, size_t maxBytes);

// Standard base64 (RFC 4648, with padding): [A-Za-z0-9+/=] only.
std::string base64Encode(std::string_view bytes);

// A file-name stem of at most `maxBytes` bytes: ASCII letters and digits kept, everything else
// '_' (so never '.', '/' or a leading '-'); never empty.
std::string fileNameStem(std::string_view name, size_t maxBytes);

// 64-bit FNV-1a, and its first 8 hex digits: a short, stable tag for a string.
uint64_t fnv1a64(std::string_view s);
std::string shortHash(std::string_view s);

// Whether `s` could name a file on Linux at all: no NUL, at most 4095 bytes, no path
// component over 255 bytes. What cannot is never handed to the file system as a path.
bool couldBeFilePath(std::string_view s);

}  // namespace toonkit
