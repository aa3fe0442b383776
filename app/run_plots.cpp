#include "app/run_plots.h"

#include "app/output_files.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace clearview::app {

bool renderPlots(const std::string& run_dir, const Scenario& sc) {
  namespace fs = std::filesystem;
  const fs::path dir(run_dir);
  const std::string gp_file = (dir / "plots.gp").string();
  std::ofstream gp(gp_file);
  gp << "# gnuplot script for this run (clearview sim); run: gnuplot plots.gp\n"
        "set datafile separator ','\n"
        "set terminal pngcairo size 900,700 font ',10'\n"
        "state(s) = s eq 'S' ? 0 : s eq 'A' ? 1 : s eq 'C' ? 2 : 3\n"
        "nan(x) = x < 0 ? NaN : x\n"
        "\n# Image-plane trails (Fig. 4 style)\n"
        "set output 'image_trails.png'\n"
        "set title 'Image-plane trails: "
     << sc.name
     << "'\n"
        "set xlabel 'u (px)'; set ylabel 'v (px)'\n"
        "set xrange [0:"
     << sc.camera.width << "]; set yrange [" << sc.camera.height
     << ":0]\n"
        "set size ratio -1\n"
        "set key outside bottom center horizontal\n"
        "plot 'log.csv' using 'tool_u':'tool_v' with lines lw 2 lc rgb '#1f77b4' title 'tool point', \\\n"
        "     '' using 'goal_u':'goal_v' with lines lw 2 lc rgb '#ff7f0e' title 'goal centroid', \\\n"
        "     '' using 'occluder_u':'occluder_v' with lines lw 2 lc rgb '#7f7f7f' title 'occluder centroid', "
        "\\\n"
        "     '' using 'tool_u':'tool_v' every ::0::0 with points pt 7 ps 1.5 lc rgb '#1f77b4' notitle, \\\n"
        "     '' using 'goal_u':'goal_v' every ::0::0 with points pt 7 ps 1.5 lc rgb '#ff7f0e' notitle\n"
        "unset size; set size noratio; set autoscale; unset title\n"
        "\n# Master vs slave velocity in the camera frame (Fig. 5 style)\n"
        "set output 'velocities.png'\n"
        "set multiplot layout 3,1 title 'Master (dashed) and slave (solid) TCP velocity in the camera "
        "frame'\n"
        "set key below horizontal\n"  // a legend inside lay over the curves

        "set xlabel ''\n"
        "set ylabel 'v_x (m/s)'\n"
        "plot 'log.csv' using 't':'master_vx' with lines dt 2 lc rgb '#d62728' title 'master', '' using "
        "'t':'tcp_vx' "
        "with lines lc rgb '#d62728' title 'slave'\n"
        "set ylabel 'v_y (m/s)'\n"
        "plot 'log.csv' using 't':'master_vy' with lines dt 2 lc rgb '#2ca02c' notitle, '' using "
        "'t':'tcp_vy' with "
        "lines lc rgb '#2ca02c' notitle\n"
        "set ylabel 'v_z (m/s)'; set xlabel 't (s)'\n"
        "plot 'log.csv' using 't':'master_vz' with lines dt 2 lc rgb '#1f77b4' notitle, '' using "
        "'t':'tcp_vz' with "
        "lines lc rgb '#1f77b4' notitle\n"
        "unset multiplot\n"
        "\n# FSM state and occlusion margin\n"
        "set output 'states.png'\n"
        "set multiplot layout 2,1 title 'FSM state and occlusion margin'\n"
        "set xlabel ''; set ylabel 'state'\n"
        "set ytics ('S_S' 0, 'S_A' 1, 'S_C' 2, 'S_O' 3); set yrange [-0.5:3.5]\n"
        "set key below horizontal\n"  // a legend inside lay over the curves

        "plot 'log.csv' using 't':(column('stalled') > 0 ? 3.4 : NaN) with points pt 5 ps 0.3 lc rgb "
        "'#d62728' title 'operator stalled', '' using 't':(state(strcol('state'))) with steps lw 2 lc rgb "
        "'#9467bd' notitle\n"
        "set ytics auto; set yrange [-60:260]; set xlabel 't (s)'; set ylabel 'margin (px, clipped to 260)'\n"
        "set key below horizontal\n"  // a legend inside lay over the curves

        "plot 'log.csv' using 't':(nan(column('true_occlusion_margin'))) with lines lc rgb '#8c564b' title "
        "'true "
        "(signed, negative = hidden)', '' using 't':(nan(column('occlusion_margin'))) with lines dt 2 lc rgb "
        "'#17becf' "
        "title 'measured, controller', '' using 't':'path_clearance' with lines lc rgb '#ff7f0e' title "
        "'tool-goal "
        "path clearance', 0 with lines lc rgb 'black' notitle, "
     << sc.controller.occlusion_enter_margin << " with lines dt 3 lc rgb '#d62728' title 'S_O entry margin', "
     << sc.controller.occlusion_exit_clearance
     << " with lines dt 4 lc rgb '#2ca02c' title 'S_O exit clearance'\n"
        "unset multiplot\n";
  closeChecked(gp, gp_file);
  const std::string cmd = "cd '" + dir.string() + "' && gnuplot plots.gp > plots.log 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "warning: gnuplot could not render the plots (see %s/plots.log)\n", dir.c_str());
    return false;
  }
  return true;
}

}  // namespace clearview::app
