#include "toonkit/validate/report_html.h"

#include <stdexcept>

#include "toonkit/export/templates.h"
#include "toonkit/util/text.h"

namespace toonkit {

namespace {
void replaceOnce(std::string& page, const std::string& key, const std::string& value,
                 const std::string& name) {
    const size_t at = page.find(key);
    if (at == std::string::npos || page.find(key, at + key.size()) != std::string::npos)
        throw std::logic_error(name + " must hold " + key + " exactly once");
    page.replace(at, key.size(), value);
}
}  // namespace

std::string fillReportTemplate(const std::string& name, const std::string& titleText,
                               const std::string& bodyHtml) {
    const std::string path = "report_templates/" + name;
    std::string page = exportTemplate(path);
    // The body goes in last so that text inside it is never read as a placeholder.
    replaceOnce(page, "{{title}}", htmlText(titleText), path);
    replaceOnce(page, "{{body}}", bodyHtml, path);
    return page;
}

}  // namespace toonkit
