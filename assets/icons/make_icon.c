/* Draws the weft application icon with cairo: six ribbons in three directions (a kagome weave,
 * the triaxial pattern weft generates) on a dark rounded square, with true over/under at every
 * crossing (each crossing is redrawn on top for the ribbon that goes over).
 * Writes weft.svg (scalable) and weft.png (256 x 256). Not part of the build; regenerate with
 *   cc make_icon.c $(pkg-config --cflags --libs cairo) -lm -o make_icon && ./make_icon        */
#include <cairo-svg.h>
#include <cairo.h>
#include <math.h>

#define N 6
static const double colors[3][3] = {{0.93, 0.43, 0.31}, {0.35, 0.67, 0.95}, {0.47, 0.82, 0.55}};

/* ribbon k: direction angle a, offset o from the centre (units of the 256 canvas) */
static void ribbon(int k, double* a, double* o) {
  *a = (k % 3) * M_PI / 3 + M_PI / 2;
  *o = (k < 3 ? -1 : 1) * 38;
}

static void band(cairo_t* cr, int k, double half) {
  double a, o;
  ribbon(k, &a, &o);
  double dx = cos(a), dy = sin(a), nx = -dy, ny = dx;
  double cx = 128 + nx * o, cy = 128 + ny * o;
  cairo_move_to(cr, cx - dx * half, cy - dy * half);
  cairo_line_to(cr, cx + dx * half, cy + dy * half);
}

/* the rectangle covered by ribbon k (half length, half width) */
static void strip(cairo_t* cr, int k, double half, double halfWidth) {
  double a, o;
  ribbon(k, &a, &o);
  double dx = cos(a), dy = sin(a), nx = -dy, ny = dx;
  double cx = 128 + nx * o, cy = 128 + ny * o;
  cairo_move_to(cr, cx - dx * half + nx * halfWidth, cy - dy * half + ny * halfWidth);
  cairo_line_to(cr, cx + dx * half + nx * halfWidth, cy + dy * half + ny * halfWidth);
  cairo_line_to(cr, cx + dx * half - nx * halfWidth, cy + dy * half - ny * halfWidth);
  cairo_line_to(cr, cx - dx * half - nx * halfWidth, cy - dy * half - ny * halfWidth);
  cairo_close_path(cr);
}

static void stroke_ribbon(cairo_t* cr, int k) {
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  band(cr, k, 96);
  cairo_set_source_rgb(cr, 0.09, 0.10, 0.12);
  cairo_set_line_width(cr, 25);
  cairo_stroke(cr);
  band(cr, k, 96);
  const double* c = colors[k % 3];
  cairo_set_source_rgb(cr, c[0], c[1], c[2]);
  cairo_set_line_width(cr, 18);
  cairo_stroke(cr);
}

static void draw(cairo_t* cr) {
  double r = 48, s = 256;
  cairo_new_sub_path(cr);
  cairo_arc(cr, s - r, r, r, -M_PI / 2, 0);
  cairo_arc(cr, s - r, s - r, r, 0, M_PI / 2);
  cairo_arc(cr, r, s - r, r, M_PI / 2, M_PI);
  cairo_arc(cr, r, r, r, M_PI, 3 * M_PI / 2);
  cairo_close_path(cr);
  cairo_pattern_t* g = cairo_pattern_create_linear(0, 0, 0, s);
  cairo_pattern_add_color_stop_rgb(g, 0, 0.17, 0.19, 0.23);
  cairo_pattern_add_color_stop_rgb(g, 1, 0.09, 0.10, 0.12);
  cairo_set_source(cr, g);
  cairo_fill_preserve(cr);
  cairo_pattern_destroy(g);
  cairo_clip(cr);
  for (int k = 0; k < N; ++k) stroke_ribbon(cr, k);
  /* over/under: at each crossing of ribbons i < j, ribbon i goes over when (i + j) is odd */
  for (int i = 0; i < N; ++i)
    for (int j = i + 1; j < N; ++j) {
      if (i % 3 == j % 3) continue; /* parallel */
      int over = ((i + j + (i / 3)) % 2) ? i : j;
      double ai, oi, aj, oj;
      ribbon(i, &ai, &oi);
      ribbon(j, &aj, &oj);
      /* intersection of n_i . p = o_i and n_j . p = o_j (p relative to the centre) */
      double nix = -sin(ai), niy = cos(ai), njx = -sin(aj), njy = cos(aj);
      double det = nix * njy - niy * njx;
      double px = (oi * njy - niy * oj) / det, py = (nix * oj - oi * njx) / det;
      (void)px;
      (void)py;
      /* clip to the under ribbon's strip (slightly widened): inside it the over ribbon is redrawn,
       * so the patch ends exactly where the two ribbons stop overlapping (no seams) */
      int under = over == i ? j : i;
      cairo_save(cr);
      strip(cr, under, 96, 16);
      cairo_clip(cr);
      stroke_ribbon(cr, over);
      cairo_restore(cr);
    }
}

int main(void) {
  cairo_surface_t* svg = cairo_svg_surface_create("weft.svg", 256, 256);
  cairo_t* cr = cairo_create(svg);
  draw(cr);
  cairo_destroy(cr);
  cairo_surface_destroy(svg);
  cairo_surface_t* png = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 256, 256);
  cr = cairo_create(png);
  draw(cr);
  cairo_destroy(cr);
  cairo_surface_write_to_png(png, "weft.png");
  cairo_surface_destroy(png);
  return 0;
}
