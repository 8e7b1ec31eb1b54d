<?xml version="1.0"?>
<opencv_storage>
<cam01>
  <camera_matrix type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      1681.244873046875 0.0 532.97369384375 0.0 1681.075439453125 948.137390140625 0.0 0.0 1.0</data></camera_matrix>
  <distortion_coefficients type_id="opencv-matrix">
    <rows>1</rows>
    <cols>4</cols>
    <dt>d</dt>
    <data>
      -0.000721609375 0.002187234375 9.5e-06 1.078125e-05</data></distortion_coefficients>
  <R type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      0.5536380477336262 0.804671986738351 0.21444790943316266 0.43453007438387503 -0.059464893499755755 -0.8986921279821064 -0.7104002579937898 0.5907342212870502 -0.38257620579792895</data></R>
  <T type_id="opencv-matrix">
    <rows>3</rows>
    <cols>1</cols>
    <dt>d</dt>
    <data>
      0.3211048899999996 0.9563320600000009 2.8907130499999996</data></T>
  <image_width>1088</image_width>
  <image_height>1920</image_height>
</cam01>
<cam02>
  <camera_matrix type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      1673.729614265625 0.0 534.494567875 0.0 1673.79724121875 963.225891109375 0.0 0.0 1.0</data></camera_matrix>
  <distortion_coefficients type_id="opencv-matrix">
    <rows>1</rows>
    <cols>4</cols>
    <dt>d</dt>
    <data>
      -0.000747609375 0.00213728125 1.51875e-05 4.546875e-06</data></distortion_coefficients>
  <R type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      -0.19668322170919234 0.9795232273095063 -0.04301113180634203 0.31478107085299994 0.02153908797812712 -0.9489198834051848 -0.9285626460991911 -0.20017570994064277 -0.3125717476340886</data></R>
  <T type_id="opencv-matrix">
    <rows>3</rows>
    <cols>1</cols>
    <dt>d</dt>
    <data>
      -0.11152829000000017 0.7766184800000001 3.0675519599999994</data></T>
  <image_width>1088</image_width>
  <image_height>1920</image_height>
</cam02>
<cam03>
  <camera_matrix type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      1681.598388671875 0.0 513.20837403125 0.0 1681.509887703125 955.005126953125 0.0 0.0 1.0</data></camera_matrix>
  <distortion_coefficients type_id="opencv-matrix">
    <rows>1</rows>
    <cols>4</cols>
    <dt>d</dt>
    <data>
      -0.000729765625 0.00215034375 -8.46875e-06 -8.078125e-06</data></distortion_coefficients>
  <R type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      -0.7406411301478628 -0.6704153360235376 -0.04465415498856934 -0.25251118212268786 0.3393170985114386 -0.9061467925015136 0.6226466246887545 -0.6598539110153288 -0.4205995683324883</data></R>
  <T type_id="opencv-matrix">
    <rows>3</rows>
    <cols>1</cols>
    <dt>d</dt>
    <data>
      -0.7934803899999996 0.32283594000000126 4.353514870000001</data></T>
  <image_width>1088</image_width>
  <image_height>1920</image_height>
</cam03>
<cam04>
  <camera_matrix type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      1675.234985359375 0.0 540.106201171875 0.0 1675.204223640625 964.0302734375 0.0 0.0 1.0</data></camera_matrix>
  <distortion_coefficients type_id="opencv-matrix">
    <rows>1</rows>
    <cols>4</cols>
    <dt>d</dt>
    <data>
      -0.000744265625 0.002104171875 4.328125e-06 3.109375e-06</data></distortion_coefficients>
  <R type_id="opencv-matrix">
    <rows>3</rows>
    <cols>3</cols>
    <dt>d</dt>
    <data>
      0.25863314476433624 -0.8750957959209225 -0.40904308378315896 -0.49590579729377526 0.2431071852246936 -0.8336524076031634 0.8289670298870362 0.41845698040975854 -0.3710895025551276</data></R>
  <T type_id="opencv-matrix">
    <rows>3</rows>
    <cols>1</cols>
    <dt>d</dt>
    <data>
      0.5030217200000007 0.04894934000000083 4.406564460000002</data></T>
  <image_width>1088</image_width>
  <image_height>1920</image_height>
</cam04>
</opencv_storage>
