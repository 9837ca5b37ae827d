<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="index_point" title="index point" category="passive" taxonomy="" object="keyboard" qr="7"/>
