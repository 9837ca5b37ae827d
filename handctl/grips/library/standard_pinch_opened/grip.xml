<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="standard_pinch_opened" title="standard precision pinch opened" category="two-step" taxonomy="pinch" object="keys" qr="4"/>
