#include "svg_check.h"

#include <cctype>
#include <vector>

namespace jp::testing {

namespace {

bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == ':' || c == '-' || c == '_' ||
         c == '.';
}

}  // namespace

std::string xml_problem(std::string_view text, std::string_view root) {
  std::vector<std::string> open;
  bool seen_root = false;
  size_t i = 0;
  const auto at = [&](size_t pos) { return " at byte " + std::to_string(pos); };
  while (i < text.size()) {
    if (text[i] != '<') {
      if (open.empty() && !std::isspace(static_cast<unsigned char>(text[i]))) {
        return "text outside the root element" + at(i);
      }
      ++i;
      continue;
    }
    const std::string_view rest = text.substr(i);
    if (rest.starts_with("<?")) {
      const size_t end = text.find("?>", i + 2);
      if (end == std::string_view::npos) return "unterminated processing instruction" + at(i);
      i = end + 2;
      continue;
    }
    if (rest.starts_with("<!--")) {
      const size_t end = text.find("-->", i + 4);
      if (end == std::string_view::npos) return "unterminated comment" + at(i);
      i = end + 3;
      continue;
    }
    if (rest.starts_with("<![CDATA[")) {
      const size_t end = text.find("]]>", i + 9);
      if (end == std::string_view::npos) return "unterminated CDATA" + at(i);
      i = end + 3;
      continue;
    }
    if (rest.starts_with("<!")) {  // DOCTYPE
      const size_t end = text.find('>', i + 2);
      if (end == std::string_view::npos) return "unterminated declaration" + at(i);
      i = end + 1;
      continue;
    }
    const bool closing = rest.starts_with("</");
    size_t j = i + (closing ? 2 : 1);
    const size_t name_begin = j;
    while (j < text.size() && is_name_char(text[j])) ++j;
    const std::string name(text.substr(name_begin, j - name_begin));
    if (name.empty()) return "tag without a name" + at(i);
    bool self_closing = false;
    // Attributes: name="value" or name='value'.
    while (true) {
      while (j < text.size() && std::isspace(static_cast<unsigned char>(text[j]))) ++j;
      if (j >= text.size()) return "unterminated tag <" + name + ">" + at(i);
      if (text[j] == '>') {
        ++j;
        break;
      }
      if (text[j] == '/' && j + 1 < text.size() && text[j + 1] == '>' && !closing) {
        self_closing = true;
        j += 2;
        break;
      }
      if (closing) return "attributes in closing tag </" + name + ">" + at(j);
      const size_t attr_begin = j;
      while (j < text.size() && is_name_char(text[j])) ++j;
      if (j == attr_begin) return "bad attribute in <" + name + ">" + at(j);
      while (j < text.size() && std::isspace(static_cast<unsigned char>(text[j]))) ++j;
      if (j >= text.size() || text[j] != '=') return "attribute without value in <" + name + ">" + at(j);
      ++j;
      while (j < text.size() && std::isspace(static_cast<unsigned char>(text[j]))) ++j;
      if (j >= text.size() || (text[j] != '"' && text[j] != '\'')) {
        return "unquoted attribute in <" + name + ">" + at(j);
      }
      const char quote = text[j];
      const size_t end = text.find(quote, j + 1);
      if (end == std::string_view::npos) return "unterminated attribute value" + at(j);
      if (text.substr(j + 1, end - j - 1).find('<') != std::string_view::npos) {
        return "'<' inside an attribute value" + at(j);
      }
      j = end + 1;
    }
    if (closing) {
      if (open.empty() || open.back() != name) {
        return "closing </" + name + "> does not match " +
               (open.empty() ? std::string("anything") : "<" + open.back() + ">") + at(i);
      }
      open.pop_back();
    } else {
      if (open.empty()) {
        if (seen_root) return "second root element <" + name + ">" + at(i);
        if (name != root) return "root element is <" + name + ">, expected <" + std::string(root) + ">";
        seen_root = true;
      }
      if (!self_closing) open.push_back(name);
    }
    i = j;
  }
  if (!seen_root) return "no root element";
  if (!open.empty()) return "unclosed <" + open.back() + ">";
  return {};
}

}  // namespace jp::testing
