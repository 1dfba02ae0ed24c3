%YAML:1.
---Ñimage_width: ÿ_0
Ke.-_: 
