// A minimal XML well-formedness check for the SVG files the renderer writes: a prolog or root
// element, balanced and properly nested tags, quoted attributes, terminated comments and CDATA.
#pragma once

#include <string>
#include <string_view>

namespace jp::testing {

// Empty when `text` is well-formed XML with root element `root`, else the first problem.
std::string xml_problem(std::string_view text, std::string_view root = "svg");

}  // namespace jp::testing
