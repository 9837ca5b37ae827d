<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="open_palm" title="open palm" category="passive" taxonomy="" object="plate" qr="8"/>
