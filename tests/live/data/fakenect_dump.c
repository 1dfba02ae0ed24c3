/* Receives depth frames through libfreenect's async API (under fakenect:
 * the recording named by FAKENECT_PATH) and writes each to OUT_DIR/NNNN.raw
 * (640x480 little-endian uint16). Built and run by kinect_fakenect_test. */
#include <libfreenect.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char* out_dir;
static int frames;

static void depth_cb(freenect_device* dev, void* depth, uint32_t timestamp) {
  (void)dev; (void)timestamp;
  char path[4096];
  snprintf(path, sizeof path, "%s/%04d.raw", out_dir, frames++);
  FILE* f = fopen(path, "wb");
  if (!f || fwrite(depth, 640 * 480 * 2, 1, f) != 1) { fprintf(stderr, "cannot write %s\n", path); exit(1); }
  fclose(f);
}

int main(int argc, char** argv) {
  if (argc != 2) { fprintf(stderr, "usage: fakenect_dump OUT_DIR\n"); return 2; }
  out_dir = argv[1];
  freenect_context* ctx;
  freenect_device* dev;
  if (freenect_init(&ctx, NULL) < 0) return 3;
  if (freenect_open_device(ctx, &dev, 0) < 0) return 4;
  freenect_set_depth_mode(dev, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT));
  freenect_set_depth_callback(dev, depth_cb);
  freenect_start_depth(dev);
  while (freenect_process_events(ctx) >= 0) {
  }
  freenect_stop_depth(dev);
  freenect_close_device(dev);
  freenect_shutdown(ctx);
  printf("%d\n", frames);
  return 0;
}
