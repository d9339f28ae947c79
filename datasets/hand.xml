<!-- An articulated human hand and forearm for the gesture renders (handcoach.datasets.hand).
     Palm at the origin, fingers along +z, palm facing -y (towards a camera on -y), thumb on +x
     (a right hand). Lengths in metres (adult, about 19 cm wrist to middle fingertip). Joint
     angles come from hand.py's poses; there is no dynamics here, only kinematics for rendering.
     Geom groups: 0 hand, 1 bare forearm, 2 sleeve, 3 watch (2 and 3 shown per appearance). -->
<mujoco model="hand">
  <compiler angle="degree"/>
  <visual>
    <quality offsamples="4"/>
    <global ipd="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <map znear="0.05" zfar="5"/>
  </visual>
  <asset>
    <material name="skin" specular="0.18" shininess="0.25" reflectance="0"/>
    <material name="nail" specular="0.25" shininess="0.5" reflectance="0"/>
    <material name="cloth" specular="0.02" shininess="0.05" reflectance="0"/>
  </asset>
  <default>
    <geom type="capsule" contype="0" conaffinity="0" group="0"/>
    <default class="skin"><geom material="skin" rgba="0.80 0.60 0.48 1"/></default>
    <default class="palmskin"><geom material="skin" rgba="0.86 0.66 0.55 1"/></default>
    <default class="nail"><geom type="ellipsoid" material="nail" rgba="0.92 0.78 0.74 1"/></default>
    <default class="arm"><geom material="skin" group="1" rgba="0.80 0.60 0.48 1"/></default>
    <default class="sleeve"><geom material="cloth" group="2" rgba="0.20 0.25 0.45 1"/></default>
    <default class="watch"><geom material="nail" group="3" rgba="0.15 0.15 0.17 1"/></default>
  </default>
  <worldbody>
    <light name="key" mode="fixed" directional="true" pos="0 -1 1" dir="0 1 -1" diffuse="0.6 0.6 0.6" specular="0.15 0.15 0.15" castshadow="false"/>
    <light name="fill" mode="fixed" directional="true" pos="0 -1 0" dir="0 1 0" diffuse="0.2 0.2 0.2" specular="0 0 0" castshadow="false"/>
    <body name="palm">
      <!-- metacarpals side by side give the palm its rounded back and knuckle ridge -->
      <geom name="palm_core" class="skin" type="box" size="0.028 0.0095 0.036" pos="0 0 0.004"/>
      <geom name="mc_index" class="skin" fromto="0.023 0.001 -0.030 0.0265 0.001 0.043" size="0.0115"/>
      <geom name="mc_middle" class="skin" fromto="0.008 0.0015 -0.032 0.0085 0.0015 0.046" size="0.0120"/>
      <geom name="mc_ring" class="skin" fromto="-0.007 0.001 -0.031 -0.009 0.001 0.043" size="0.0115"/>
      <geom name="mc_little" class="skin" fromto="-0.020 0.0 -0.028 -0.0255 0.0 0.036" size="0.0105"/>
      <geom name="palm_pad" class="palmskin" type="ellipsoid" size="0.029 0.0075 0.038" pos="0 -0.0055 0.004"/>
      <geom name="thenar" class="palmskin" type="ellipsoid" size="0.017 0.012 0.026" pos="0.021 -0.0075 -0.022" euler="0 -25 0"/>
      <geom name="hypothenar" class="palmskin" type="ellipsoid" size="0.012 0.010 0.028" pos="-0.022 -0.005 -0.016"/>
      <site name="palm_centre" pos="0 -0.01 0.005"/>
      <body name="index1" pos="0.0265 0 0.044" euler="0 4 0">
        <joint name="index_abd" axis="0 1 0" range="-25 25"/>
        <joint name="index_mcp" axis="1 0 0" range="-30 95"/>
        <geom name="index_knuckle" class="skin" type="sphere" size="0.0105"/>
        <geom name="index_p1" class="skin" fromto="0 0 0 0 0 0.038" size="0.0097"/>
        <body name="index2" pos="0 0 0.038">
          <joint name="index_pip" axis="1 0 0" range="-5 115"/>
          <geom name="index_p2" class="skin" fromto="0 0 0 0 0 0.024" size="0.0089"/>
          <body name="index3" pos="0 0 0.024">
            <joint name="index_dip" axis="1 0 0" range="-5 90"/>
            <geom name="index_p3" class="skin" fromto="0 0 0 0 0 0.0129" size="0.0081"/>
            <geom name="index_nail" class="nail" pos="0 0.0065 0.0126" size="0.0057 0.0023 0.0076"/>
            <site name="index_tip" pos="0 0 0.021"/>
          </body>
        </body>
      </body>
      <body name="middle1" pos="0.0085 0 0.047" euler="0 0 0">
        <joint name="middle_abd" axis="0 1 0" range="-25 25"/>
        <joint name="middle_mcp" axis="1 0 0" range="-30 95"/>
        <geom name="middle_knuckle" class="skin" type="sphere" size="0.0107"/>
        <geom name="middle_p1" class="skin" fromto="0 0 0 0 0 0.044" size="0.0099"/>
        <body name="middle2" pos="0 0 0.044">
          <joint name="middle_pip" axis="1 0 0" range="-5 115"/>
          <geom name="middle_p2" class="skin" fromto="0 0 0 0 0 0.028" size="0.0091"/>
          <body name="middle3" pos="0 0 0.028">
            <joint name="middle_dip" axis="1 0 0" range="-5 90"/>
            <geom name="middle_p3" class="skin" fromto="0 0 0 0 0 0.0127" size="0.0083"/>
            <geom name="middle_nail" class="nail" pos="0 0.0066 0.0126" size="0.0058 0.0023 0.0076"/>
            <site name="middle_tip" pos="0 0 0.021"/>
          </body>
        </body>
      </body>
      <body name="ring1" pos="-0.009 0 0.044" euler="0 -4 0">
        <joint name="ring_abd" axis="0 1 0" range="-25 25"/>
        <joint name="ring_mcp" axis="1 0 0" range="-30 95"/>
        <geom name="ring_knuckle" class="skin" type="sphere" size="0.0102"/>
        <geom name="ring_p1" class="skin" fromto="0 0 0 0 0 0.041" size="0.0094"/>
        <body name="ring2" pos="0 0 0.041">
          <joint name="ring_pip" axis="1 0 0" range="-5 115"/>
          <geom name="ring_p2" class="skin" fromto="0 0 0 0 0 0.027" size="0.0086"/>
          <body name="ring3" pos="0 0 0.027">
            <joint name="ring_dip" axis="1 0 0" range="-5 90"/>
            <geom name="ring_p3" class="skin" fromto="0 0 0 0 0 0.0122" size="0.0078"/>
            <geom name="ring_nail" class="nail" pos="0 0.0062 0.0120" size="0.0055 0.0022 0.0072"/>
            <site name="ring_tip" pos="0 0 0.02"/>
          </body>
        </body>
      </body>
      <body name="little1" pos="-0.026 0 0.037" euler="0 -9 0">
        <joint name="little_abd" axis="0 1 0" range="-25 25"/>
        <joint name="little_mcp" axis="1 0 0" range="-30 95"/>
        <geom name="little_knuckle" class="skin" type="sphere" size="0.0091"/>
        <geom name="little_p1" class="skin" fromto="0 0 0 0 0 0.033" size="0.0084"/>
        <body name="little2" pos="0 0 0.033">
          <joint name="little_pip" axis="1 0 0" range="-5 115"/>
          <geom name="little_p2" class="skin" fromto="0 0 0 0 0 0.02" size="0.0077"/>
          <body name="little3" pos="0 0 0.02">
            <joint name="little_dip" axis="1 0 0" range="-5 90"/>
            <geom name="little_p3" class="skin" fromto="0 0 0 0 0 0.0109" size="0.0071"/>
            <geom name="little_nail" class="nail" pos="0 0.0057 0.0108" size="0.0050 0.0020 0.0065"/>
            <site name="little_tip" pos="0 0 0.018"/>
          </body>
        </body>
      </body>
      <body name="thumb1" pos="0.020 -0.006 -0.034">
        <joint name="thumb_cmc_abd" axis="0 1 0" range="-30 60"/>
        <joint name="thumb_cmc_flex" axis="0.372 -0.62 -0.691" range="-30 80"/>
        <geom name="thumb_p1" class="skin" fromto="0 0 0 0.0221 -0.018 0.0281" size="0.0135"/>
        <body name="thumb2" pos="0.0221 -0.018 0.0281">
          <joint name="thumb_mcp" axis="0.397 -0.662 -0.636" range="-20 80"/>
          <geom name="thumb_p2" class="skin" fromto="0 0 0 0.0108 -0.0135 0.0208" size="0.0120"/>
          <body name="thumb3" pos="0.0108 -0.0135 0.0208">
            <joint name="thumb_ip" axis="0.397 -0.662 -0.636" range="-20 85"/>
            <geom name="thumb_p3" class="skin" fromto="0 0 0 0.0068 -0.0085 0.0131" size="0.0110"/>
            <geom name="thumb_nail" class="nail" pos="0.0052 0.0004 0.0125" size="0.0072 0.0028 0.0085" zaxis="0.6 0.7 -0.3"/>
            <site name="thumb_tip" pos="0.0084 -0.0105 0.0162"/>
          </body>
        </body>
      </body>
      <body name="forearm" pos="0 0.001 -0.040">
        <joint name="wrist_flex" axis="1 0 0" range="-80 80"/>
        <joint name="wrist_dev" axis="0 1 0" range="-30 30"/>
        <geom name="wrist" class="arm" type="ellipsoid" size="0.029 0.0165 0.026" pos="0 0 -0.006"/>
        <geom name="radius" class="arm" fromto="0.011 0 -0.015 0.015 0.002 -0.42" size="0.0185"/>
        <geom name="ulna" class="arm" fromto="-0.011 0 -0.015 -0.016 0.003 -0.42" size="0.0180"/>
        <geom name="watch_band" class="watch" type="ellipsoid" pos="0 0.001 -0.030" size="0.0312 0.0205 0.0075"/>
        <geom name="watch_face" class="watch" type="cylinder" fromto="0 0.017 -0.030 0 0.0245 -0.030" size="0.0125"/>
        <geom name="sleeve" class="sleeve" type="cylinder" fromto="0 0.001 -0.08 0 0.003 -0.46" size="0.037"/>
        <geom name="cuff" class="sleeve" type="cylinder" fromto="0 0.001 -0.08 0 0.001 -0.095" size="0.039"/>
        <site name="elbow" pos="0 0 -0.40"/>
      </body>
    </body>
  </worldbody>
</mujoco>
