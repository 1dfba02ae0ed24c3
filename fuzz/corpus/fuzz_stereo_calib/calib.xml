<?xml version="1.0"?>
<opencv_storage>
<image_width>64</image_width><image_height>48</image_height>
<K1 type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>500.0 0.0 320.0 0.0 500.0 240.0 0.0 0.0 1.0</data></K1>
<D1 type_id="opencv-matrix"><rows>1</rows><cols>4</cols><dt>d</dt><data>0 0 0 0</data></D1>
<K2 type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>500.0 0.0 320.0 0.0 500.0 240.0 0.0 0.0 1.0</data></K2>
<D2 type_id="opencv-matrix"><rows>1</rows><cols>4</cols><dt>d</dt><data>0 0 0 0</data></D2>
<R type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>1 0 0 0 1 0 0 0 1</data></R>
<T type_id="opencv-matrix"><rows>3</rows><cols>1</cols><dt>d</dt><data>-0.1 0 0</data></T>
<Q type_id="opencv-matrix"><rows>4</rows><cols>4</cols><dt>d</dt><data>1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1</data></Q>
</opencv_storage>
