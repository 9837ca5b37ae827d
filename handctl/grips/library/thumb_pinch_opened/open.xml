<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="thumb_pinch_opened open">
  <Digit2 iState="2" iVelocity="297" iStartTime="0" iSendTime="1200"/>
</Pregrasp>
