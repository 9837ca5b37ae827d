<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="thumb_tripod_opened" title="thumb tripod opened" category="two-step" taxonomy="tripod" object="" qr="14"/>
