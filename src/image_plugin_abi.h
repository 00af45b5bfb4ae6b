/* The C interface of the image-decoding plugin (src/plugins/oiio_images.cpp), which the core
 * library loads with dlopen the first time a texture of an assimp scene needs decoding
 * (src/image_plugin.cpp): OpenImageIO and the 250 libraries it brings then cost start-up only to
 * processes that read such a texture. Private to the library; version 1. */
#ifndef SYNTHREG_IMAGE_PLUGIN_ABI_H
#define SYNTHREG_IMAGE_PLUGIN_ABI_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SYNTHREG_IMAGE_PLUGIN_ABI 1

typedef struct SynthregDecodedImage {
  int width, height, channels;
  int is_float;  /* 1: pixels are float, linear; 0: 8-bit values */
  void* pixels;  /* width * height * channels values, interleaved; free with synthreg_image_free */
} SynthregDecodedImage;

/* Returns SYNTHREG_IMAGE_PLUGIN_ABI. */
int synthreg_image_abi(void);
/* Decodes the file `path` (data == NULL) or the `size` bytes at `data` (named "x.<extension>"
 * to pick a reader). An image wider or higher than max_side or with more than max_pixels pixels
 * is refused before it is decoded. Returns 1 and fills *out, or 0 with a message in reason. */
int synthreg_image_decode(const char* path, const unsigned char* data, size_t size, const char* extension, int max_side,
                          unsigned long long max_pixels, SynthregDecodedImage* out, char* reason, size_t reason_size);
void synthreg_image_free(SynthregDecodedImage* image);

#ifdef __cplusplus
}
#endif

#endif
