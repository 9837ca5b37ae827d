<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="cylindrical" title="cylindrical" category="two-step" taxonomy="cylindrical" object="cup" qr="1"/>
