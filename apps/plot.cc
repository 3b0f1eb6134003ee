#include "apps/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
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

namespace {

std::string PrintNumber(double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

// The print layout [cm]: panels of equal size in fixed margins, the title above, the x label
// and the key (two entries a row) below the last panel, so that the key never hides data.
struct PrintLayout {
  double width = 0, height = 0;
  double left = 2.1, right = 0.55, top = 0.75, bottom = 0, spacing = 0.3;
  int key_rows = 0;
  int key_columns = 2;
};

PrintLayout Layout(const PlotFigure& figure) {
  PrintLayout l;
  int entries = 0;
  std::size_t longest = 0;
  for (const PlotPanel& panel : figure.panels) {
    for (const PlotSeries& s : panel.series) {
      entries += s.title.empty() ? 0 : 1;
      longest = std::max(longest, s.title.size());
    }
  }
  // Two entries a row where two fit across the figure (a character at the key's size about
  // 0.7 em wide, the line sample and gaps 2 cm), one otherwise.
  const double column =
      0.7 * 0.0353 * (figure.print_font_pt - 1) * static_cast<double>(longest) + 2.0;
  l.key_columns = 2.0 * column <= figure.print_width_cm ? 2 : 1;
  l.key_rows = (entries + l.key_columns - 1) / l.key_columns;
  const double line = 0.045 * figure.print_font_pt;  // a text line [cm] (8 pt: 0.36 cm)
  // The x tick labels and the x label, then the key's rows (at 1 pt less).
  l.bottom = 3.3 * line + 1.5 * line * l.key_rows + 0.2;
  l.width = figure.print_width_cm;
  const double panels = static_cast<double>(figure.panels.size());
  l.height = l.top + l.bottom + panels * figure.print_panel_height_cm + (panels - 1) * l.spacing;
  return l;
}

// The plot commands of every panel (the same for each format).
std::string PrintBody(const PlotFigure& figure) {
  std::ostringstream gp;
  const int panels = static_cast<int>(figure.panels.size());
  const PrintLayout l = Layout(figure);
  gp << "set grid lc rgb '#d0d0d0'\n"
     << "set key at screen 0.5, screen 0.01 center bottom horizontal maxcols " << l.key_columns
     << " samplen 2.5 spacing 1.0 font '," << figure.print_font_pt - 1 << "'\n"
     << (figure.logscale_x ? "set logscale x\nset offsets graph 0.06, graph 0.06, graph 0.06, "
                             "graph 0.06\n"
                           : "unset logscale x\n")
     << "set multiplot layout " << panels << ",1 title " << GnuplotQuoted(figure.title)
     << " margins screen " << PrintNumber(l.left / l.width) << ", screen "
     << PrintNumber(1.0 - l.right / l.width) << ", screen " << PrintNumber(l.bottom / l.height)
     << ", screen " << PrintNumber(1.0 - l.top / l.height) << " spacing screen 0, screen "
     << PrintNumber(l.spacing / l.height) << "\n";
  for (int i = 0; i < panels; ++i) {
    const PlotPanel& panel = figure.panels[i];
    const bool last = i + 1 == panels;
    gp << "set ylabel " << GnuplotQuoted(panel.ylabel) << "\n";
    gp << "set xlabel " << GnuplotQuoted(last ? figure.xlabel : std::string()) << "\n";
    gp << (last ? "set format x '% h'\n" : "set format x ''\n");
    gp << (panel.logscale_y ? "set logscale y\n" : "unset logscale y\n");
    if (std::isfinite(panel.ymin) && std::isfinite(panel.ymax) && panel.ymax > panel.ymin) {
      gp << "set yrange [" << PrintNumber(panel.ymin) << ":" << PrintNumber(panel.ymax) << "]\n";
    } else {
      gp << "set autoscale y\n";
    }
    gp << "plot ";
    for (std::size_t j = 0; j < panel.series.size(); ++j) {
      const PlotSeries& s = panel.series[j];
      if (j > 0) gp << ", \\\n     ";
      gp << GnuplotQuoted(s.data) << " using " << ColumnSpec(s.x) << ':' << ColumnSpec(s.y);
      if (!s.y2.empty()) gp << ':' << ColumnSpec(s.y2);
      RequireInertCode(s.style, "style");
      gp << " with " << s.style;
      if (!s.color.empty()) gp << " lc rgb " << GnuplotQuoted(s.color);
      gp << (s.title.empty() ? std::string(" notitle") : " title " + GnuplotQuoted(s.title));
    }
    gp << "\n";
  }
  gp << "unset multiplot\nunset output\n";
  return gp.str();
}

}  // namespace

std::string GnuplotPrintScript(const PlotFigure& figure, const std::string& stem) {
  // 300 dpi for the PNG: 72-dpi points scaled by 300/72, lines too.
  constexpr double kDpi = 300.0, kPerInch = 2.54, kScale = kDpi / 72.0;
  const PrintLayout layout = Layout(figure);
  const double width = layout.width, height = layout.height;
  const std::string font = GnuplotQuoted("Sans," + std::to_string(figure.print_font_pt));
  std::ostringstream gp;
  gp << "# Drawn by longhaul: `gnuplot " << stem << ".gp` in this folder redraws " << stem
     << ".png, " << stem << ".pdf and " << stem << ".svg (" << PrintNumber(width) << " cm wide, "
     << figure.print_font_pt << " pt text).\n"
     << "set datafile separator ','\n";
  const std::string body = PrintBody(figure);
  gp << "set terminal pngcairo size " << static_cast<int>(std::lround(width / kPerInch * kDpi))
     << ',' << static_cast<int>(std::lround(height / kPerInch * kDpi)) << " font " << font
     << " fontscale " << PrintNumber(kScale) << " linewidth " << PrintNumber(kScale)
     << " noenhanced\nset output " << GnuplotQuoted(stem + ".png") << "\n"
     << body;
  gp << "set terminal pdfcairo size " << PrintNumber(width) << "cm," << PrintNumber(height)
     << "cm font " << font << " noenhanced\nset output " << GnuplotQuoted(stem + ".pdf") << "\n"
     << body;
  gp << "set terminal svg size " << static_cast<int>(std::lround(width / kPerInch * 72.0)) << ','
     << static_cast<int>(std::lround(height / kPerInch * 72.0)) << " font " << font
     << " noenhanced\nset output " << GnuplotQuoted(stem + ".svg") << "\n"
     << body;
  return gp.str();
}

void RenderFigureFormats(const PlotFigure& figure, const std::filesystem::path& png) {
  namespace fs = std::filesystem;
  const fs::path folder = png.has_parent_path() ? png.parent_path() : fs::path(".");
  const std::string stem = png.stem().string();
  const std::string temporary = "." + stem + ".tmp";
  const std::string log_name = stem + ".gnuplot.log";
  // Drawn under temporary names by a temporary script, renamed once all three exist; the kept
  // script names the final files.
  WriteFileAtomically(folder / (temporary + ".gp"),
                      [&](std::ostream& out) { out << GnuplotPrintScript(figure, temporary); });
  const std::string command = "cd " + ShellQuote(folder.string()) + " && gnuplot " +
                              ShellQuote(temporary + ".gp") + " > " + ShellQuote(log_name) +
                              " 2>&1";
  const int status = std::system(command.c_str());
  std::error_code ec;
  fs::remove(folder / (temporary + ".gp"), ec);
  const char* extensions[] = {".png", ".pdf", ".svg"};
  if (status != 0) {
    for (const char* e : extensions) fs::remove(folder / (temporary + e), ec);
    if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) {
      throw std::runtime_error(
          "gnuplot is not installed, so figures cannot be drawn (install the Debian package "
          "gnuplot-nox, or run scripts/install-deps)");
    }
    throw std::runtime_error("gnuplot failed drawing " + png.string() + "; see " +
                             (folder / log_name).string());
  }
  for (const char* e : extensions) {
    fs::rename(folder / (temporary + e), folder / (stem + e), ec);
    if (ec) throw std::runtime_error("cannot write " + (folder / (stem + e)).string());
  }
  WriteFileAtomically(folder / (stem + ".gp"),
                      [&](std::ostream& out) { out << GnuplotPrintScript(figure, stem); });
  fs::remove(folder / log_name, ec);
}

}  // namespace longhaul::apps
