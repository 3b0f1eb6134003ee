#include "apps/plot.h"

#include <algorithm>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "formats/atomic_file.h"

namespace longhaul::apps {

std::string GnuplotQuoted(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) {
    if (c == '\'') {
      quoted += "''";
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      quoted += ' ';
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

namespace {

// Single-quoted for the shell.
std::string ShellQuote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

// Throws std::invalid_argument unless `code` (a style or an expression, the program's own gnuplot
// code) is free of what could run a command or end the line: a backquote (command substitution),
// an @ (macro expansion), a control character, or a call of system().
void RequireInertCode(const std::string& code, const char* what) {
  const bool control = std::any_of(code.begin(), code.end(), [](char c) {
    return static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
  });
  if (control || code.find_first_of("`@") != std::string::npos ||
      code.find("system") != std::string::npos) {
    throw std::invalid_argument("a figure's " + std::string(what) +
                                " is not plain gnuplot code: " + GnuplotQuoted(code));
  }
}

std::string ColumnSpec(const std::string& column) {
  if (!column.empty() && column.front() == '(') {
    RequireInertCode(column, "expression");
    return column;
  }
  return "(column(" + GnuplotQuoted(column) + "))";
}

}  // namespace

std::string GnuplotScript(const PlotFigure& figure, const std::string& output_name) {
  std::ostringstream gp;
  const int panels = static_cast<int>(figure.panels.size());
  gp << "# Drawn by longhaul; run gnuplot on this script in its folder to redraw.\n"
     << "set datafile separator ','\n"
     << "set terminal pngcairo size " << figure.width << ',' << figure.panel_height * panels + 40
     << " font 'Sans,10' noenhanced\n"
     << "set output " << GnuplotQuoted(output_name) << "\n"
     << "set grid\nset key outside right top\nset lmargin 12\nset rmargin 22\n"
     << "set multiplot layout " << panels << ",1 title " << GnuplotQuoted(figure.title) << "\n";
  for (int i = 0; i < panels; ++i) {
    const PlotPanel& panel = figure.panels[i];
    gp << "set ylabel " << GnuplotQuoted(panel.ylabel) << "\n";
    gp << "set xlabel " << (i + 1 == panels ? GnuplotQuoted(figure.xlabel) : "''") << "\n";
    gp << "plot ";
    for (std::size_t j = 0; j < panel.series.size(); ++j) {
      const PlotSeries& s = panel.series[j];
      if (j > 0) gp << ", \\\n     ";
      gp << GnuplotQuoted(s.data) << " using " << ColumnSpec(s.x) << ':' << ColumnSpec(s.y);
      if (!s.y2.empty()) gp << ':' << ColumnSpec(s.y2);
      RequireInertCode(s.style, "style");
      gp << " with " << s.style;
      if (!s.color.empty()) gp << " lc rgb " << GnuplotQuoted(s.color);
      gp << " title " << GnuplotQuoted(s.title);
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

void RequireGnuplot() {
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) {
    throw std::runtime_error(
        "gnuplot is not installed, so figures cannot be drawn (install the Debian package "
        "gnuplot-nox, or run scripts/install-deps)");
  }
}

void RenderFigure(const PlotFigure& figure, const std::filesystem::path& png) {
  namespace fs = std::filesystem;
  const fs::path folder = png.has_parent_path() ? png.parent_path() : fs::path(".");
  const std::string name = png.filename().string();
  const std::string temporary = "." + name + ".tmp.png";
  const std::string script_name = png.stem().string() + ".gp";
  const std::string log_name = png.stem().string() + ".gnuplot.log";
  WriteFileAtomically(folder / script_name,
                      [&](std::ostream& out) { out << GnuplotScript(figure, temporary); });
  const std::string command = "cd " + ShellQuote(folder.string()) + " && gnuplot " +
                              ShellQuote(script_name) + " > " + ShellQuote(log_name) + " 2>&1";
  const int status = std::system(command.c_str());
  std::error_code ec;
  if (status != 0) {
    fs::remove(folder / temporary, ec);
    RequireGnuplot();
    throw std::runtime_error("gnuplot failed drawing " + png.string() + "; see " +
                             (folder / log_name).string());
  }
  fs::rename(folder / temporary, png, ec);
  if (ec) throw std::runtime_error("cannot write " + png.string() + ": " + ec.message());
  fs::remove(folder / log_name, ec);
}

PlotSeries SeriesAlongRoad(const std::string& data, const std::string& y, const std::string& title,
                           const std::string& style, const std::string& color) {
  PlotSeries series;
  series.data = data;
  series.x = "(column('s')/1000)";
  series.y = y;
  series.title = title;
  series.style = style;
  series.color = color;
  return series;
}

}  // namespace longhaul::apps
