#pragma once
// The HTML pages toonkit writes (the validate report, a plan's index) are templates kept in
// report_templates/ and embedded at build time: the page, its CSS and fixed text live there,
// the code writes only the generated body.

#include <string>

namespace toonkit {

// report_templates/<name> with {{title}} replaced by `titleText` (escaped here) and
// {{body}} by `bodyHtml` (already HTML).
std::string fillReportTemplate(const std::string& name, const std::string& titleText,
                               const std::string& bodyHtml);

}  // namespace toonkit
