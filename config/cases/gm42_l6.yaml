# The 26 operating points of the intrinsic-error study (docs/method.md section 3, GM 4.2 L L6).
# source: mode, NMEP, rpm, IVO, EVC (the table's last valve column read as EVC), MAP.
# Angles: threshold events, crank deg after firing TDC in [0, 720). Pressures in bar here
# (*_bar keys, converted to Pa on loading). EC (engineering choices, not in the source):
# which intake cam each mode uses (EIVC cam for the EIVC modes, the conventional cam for
# the two 'conventional cams' cases 14-15 and for the dual-equal phasing cases 16-22: DECP is
# the production phasing strategy of the conventional-cam engine; on the EIVC cam the test
# cell made 17-30 % more NMEP than the paper at 18-22, on the conventional cam 0-7 %,
# docs/findings/testcell_breathing.md; the NVO cases 23-26 on the engine file's low-lift NVO lobe,
# 190 deg / 5 mm: on the EIVC lobe the test cell made 1.04-1.26 of the paper's NMEP there, on the
# NVO lobe 0.97-1.09, docs/findings/testcell_breathing.md, second pass), AFR 14.5, CA50 9 deg, 10-90 30 deg
# (the docs/method.md §3 sensitivity nominals), exhaust back pressure from the fixed restriction.
defaults:
  intake_cam: eivc
  exhaust_cam: standard
  afr: 14.5
  ca50_deg: 9.0
  burn_10_90_deg: 30.0
cases:
  "1": {mode: EIVC+DICP, nmep_bar: 2.00, rpm: 750, ivo_deg: 308, evc_deg: 386, map_bar: 0.47}
  "2": {mode: EIVC+DICP, nmep_bar: 2.75, rpm: 1400, ivo_deg: 292, evc_deg: 419, map_bar: 0.89}
  "3": {mode: EIVC+DICP, nmep_bar: 3.26, rpm: 1400, ivo_deg: 299, evc_deg: 431, map_bar: 0.90}
  "4": {mode: EIVC+DICP, nmep_bar: 4.25, rpm: 1400, ivo_deg: 322, evc_deg: 456, map_bar: 0.90}
  "5": {mode: EIVC+DICP, nmep_bar: 6.00, rpm: 1400, ivo_deg: 333, evc_deg: 456, map_bar: 0.89}
  "6": {mode: EIVC+DICP, nmep_bar: 10.0, rpm: 1400, ivo_deg: 350, evc_deg: 406, map_bar: 0.89}
  "7": {mode: EIVC+DICP, nmep_bar: 3.50, rpm: 1000, ivo_deg: 301, evc_deg: 423, map_bar: 0.90}
  "8": {mode: EIVC+DICP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 308, evc_deg: 443, map_bar: 0.90}
  "9": {mode: EIVC+DICP, nmep_bar: 3.50, rpm: 2000, ivo_deg: 310, evc_deg: 449, map_bar: 0.89}
  "10": {mode: EIVC+DICP, nmep_bar: 3.50, rpm: 2600, ivo_deg: 313, evc_deg: 456, map_bar: 0.90}
  "11": {mode: EIVC+DICP, nmep_bar: 3.50, rpm: 3200, ivo_deg: 314, evc_deg: 456, map_bar: 0.93}
  "12": {mode: EIVC+DICP, nmep_bar: 3.50, rpm: 4000, ivo_deg: 315, evc_deg: 456, map_bar: 0.91}
  "13": {mode: EIVC+DICP, nmep_bar: 2.00, rpm: 1600, ivo_deg: 285, evc_deg: 446, map_bar: 0.97}
  "14": {mode: DICP_low_overlap, nmep_bar: 3.50, rpm: 1600, ivo_deg: 340, evc_deg: 406, map_bar: 0.40, intake_cam: conventional}
  "15": {mode: DICP_high_overlap, nmep_bar: 2.00, rpm: 1200, ivo_deg: 290, evc_deg: 406, map_bar: 0.55, intake_cam: conventional}
  "16": {mode: DECP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 330, evc_deg: 390, map_bar: 0.42, intake_cam: conventional}
  "17": {mode: DECP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 350, evc_deg: 410, map_bar: 0.42, intake_cam: conventional}
  "18": {mode: DECP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 370, evc_deg: 430, map_bar: 0.5, intake_cam: conventional}
  "19": {mode: DECP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 380, evc_deg: 450, map_bar: 0.61, intake_cam: conventional}
  "20": {mode: DECP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 380, evc_deg: 460, map_bar: 0.67, intake_cam: conventional}
  "21": {mode: DECP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 380, evc_deg: 470, map_bar: 0.74, intake_cam: conventional}
  "22": {mode: DECP, nmep_bar: 3.50, rpm: 1400, ivo_deg: 380, evc_deg: 480, map_bar: 0.82, intake_cam: conventional}
  "23": {mode: NVO, nmep_bar: 2.00, rpm: 1200, ivo_deg: 410, evc_deg: 360, map_bar: 0.42, intake_cam: nvo}
  "24": {mode: NVO, nmep_bar: 2.00, rpm: 1200, ivo_deg: 395, evc_deg: 375, map_bar: 0.33, intake_cam: nvo}
  "25": {mode: NVO, nmep_bar: 2.00, rpm: 1200, ivo_deg: 360, evc_deg: 365, map_bar: 0.4, intake_cam: nvo}
  "26": {mode: NVO, nmep_bar: 2.00, rpm: 1200, ivo_deg: 420, evc_deg: 350, map_bar: 0.5, intake_cam: nvo}
