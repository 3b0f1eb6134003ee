// Figures drawn by gnuplot from the CSV files a command writes.
//
// A figure is a column of panels sharing the x axis; each panel draws series read by column name
// from CSV files in the figure's folder. The gnuplot script is kept beside the PNG (NAME.gp) so a
// reader can restyle it; the PNG is drawn beside and renamed, never left partial.
//
// Text reaches the script only through GnuplotQuoted: gnuplot runs `...` (backquotes) as a shell
// command inside double-quoted strings and expands @macros outside strings, but takes a
// single-quoted string literally (a quote in it doubled). Every text of a figure (titles, labels,
// file and column names, colors, the output's name) is such a string; a line break (which would
// end the command) becomes a space. The two fields that are gnuplot code, a series' style and an
// expression in parentheses for x or y, are the program's own; RenderFigure and GnuplotScript
// refuse them (std::invalid_argument) where they hold a backquote, an @, a line break or
// `system`.
#pragma once

#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace longhaul::apps {

struct PlotSeries {
  std::string data;             // CSV file, relative to the figure's folder
  std::string x;                // column name, or a gnuplot expression in parentheses
  std::string y;                // column name, or a gnuplot expression in parentheses
  std::string title;            // legend entry
  std::string style = "lines";  // gnuplot style: lines, points pt 7 ps 0.3, ...
  std::string color;            // e.g. "#1f77b4"; empty: gnuplot's default cycle
  std::string y2 = {};          // a second y for bands (style "filledcurves ..."); empty: none
};

struct PlotPanel {
  std::string ylabel;
  std::vector<PlotSeries> series;
  // The print form (RenderFigureFormats): the y range (NaN: gnuplot's autoscale) and a
  // logarithmic y axis.
  double ymin = std::numeric_limits<double>::quiet_NaN();
  double ymax = std::numeric_limits<double>::quiet_NaN();
  bool logscale_y = false;
};

struct PlotFigure {
  std::string title;
  std::string xlabel;
  std::vector<PlotPanel> panels;
  int width = 1100;        // [px]
  int panel_height = 280;  // [px]
  // The print form (RenderFigureFormats): one journal column, text at its printed size.
  double print_width_cm = 8.5;         // [cm]
  double print_panel_height_cm = 4.0;  // [cm]
  int print_font_pt = 8;               // [pt]
  bool logscale_x = false;             // a logarithmic x axis
};

// A series of `data` against the position column s in km: x = s/1000, the rest as given.
PlotSeries SeriesAlongRoad(const std::string& data, const std::string& y, const std::string& title,
                           const std::string& style, const std::string& color);

// Throws std::runtime_error unless gnuplot can be run (for a command that draws figures to check
// before it writes anything).
void RequireGnuplot();

// Draws `figure` into `png` (its folder must exist and hold the data files). Throws
// std::runtime_error naming the log file if gnuplot is missing or fails.
void RenderFigure(const PlotFigure& figure, const std::filesystem::path& png);

// The figure for print, in three formats: NAME.png (300 dpi), NAME.pdf (pdfcairo) and NAME.svg,
// each print_width_cm wide with text of print_font_pt, from one script NAME.gp kept beside them
// (`gnuplot NAME.gp` in that folder redraws all three). Every text a user gave (titles, labels,
// names) is written by GnuplotQuoted, every style and expression checked as GnuplotScript checks
// them. Throws as RenderFigure.
void RenderFigureFormats(const PlotFigure& figure, const std::filesystem::path& png);

// The script of RenderFigureFormats drawing into `stem`.png, .pdf and .svg.
std::string GnuplotPrintScript(const PlotFigure& figure, const std::string& stem);

// `text` as a gnuplot string literal that gnuplot reads back as the text itself: single-quoted,
// each ' doubled, each control character (line breaks, tabs) replaced by a space.
std::string GnuplotQuoted(const std::string& text);

// The gnuplot script RenderFigure runs (drawing into `output_name`), for tests and reuse. Throws
// std::invalid_argument for a style or expression that could run a command (see above).
std::string GnuplotScript(const PlotFigure& figure, const std::string& output_name);

}  // namespace longhaul::apps
