<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="thumb_pinch_opened" title="thumb precision pinch opened" category="two-step" taxonomy="pinch" object="" qr="11"/>
